"""`[reward]`: the weights of the environment's reward (sim/envs/reward.py)."""

from __future__ import annotations

from typing import Annotated

from pydantic import Field

from sim.run.sections.base import Section, Table

# The largest reward weight. Only the weights' ratios shape what a policy learns, and 1e6
# leaves six orders of magnitude between any two terms; a larger one could overflow: 1e308
# times a squared error is -inf, where 1e6 times any error a run can reach stays finite (its
# speeds are bounded by the divergence check, its duration by [run]'s 1e6 s).
MAX_REWARD_WEIGHT = 1e6
Weight = Annotated[float, Field(ge=0.0, le=MAX_REWARD_WEIGHT, allow_inf_nan=False, strict=True)]


class RewardSection(Table):
    """The weights of the reward of the step-by-step environment (sim/envs/reward.py,
    docs/controllers.md): per step, `alive` minus each weight times its term (the squared
    speed, depth and wrapped heading errors in SI units, the mean squared propeller speed as
    a fraction of the largest, 1 for a contact and 1 for each sample inside a `[checks]` margin:
    a penalty, which ends the episode only with the environment's `terminate_on_margin`), each in
    [0, MAX_REWARD_WEIGHT]. `speed` weighs where a speed is commanded, `position` (the
    squared horizontal distance from (x_cmd, y_cmd), m^2) where a position is (a vehicle that
    holds station). A run (`auvsim run`, `check`, `sweep`) does not read it."""

    alive: Weight = 1.0
    speed: Weight = 1.0
    position: Weight = 1.0
    depth: Weight = 1.0
    heading: Weight = 1.0
    effort: Weight = 0.1
    contact: Weight = 100.0
    margin: Weight = 10.0


SECTION = Section("reward", RewardSection, RewardSection())
