"""The tank task's reward, and station keeping's, per vehicle and control sample
(docs/controllers.md, "The environment").

    r = alive
        - speed    * (u_r - u_cmd)^2                (m/s)^2, u_r the true surge through the water
        - position * ((x - x_cmd)^2 + (y - y_cmd)^2)  m^2, the horizontal distance from the station
        - depth    * (z - z_cmd)^2                  m^2
        - heading  * wrap(psi - psi_cmd)^2          rad^2, wrapped to (-pi, pi]
        - effort   * mean_k (f_k / f_scale_k)^2     f_scale_k = max(|lo_k|, |hi_k|), in [0, 1]
        - contact  * [the hull touched a wall or the floor in the step]
        - margin   * [the hull is inside a `[checks]` margin after the step]
                     (with `terminate_on_margin`: [a margin broke in the step], which ends it)

The errors are of the true state after the step against the commands of that sample; the
speed term counts only where a speed is commanded (u_cmd finite), the position term only where
a position is (x_cmd, y_cmd finite: a vehicle that holds station). f the actuator commands the
step held (clipped to each thruster's range [lo_k, hi_k]): propeller speeds in rev/s for the
paper's vehicle, whose thrusters share one range (n_scale = max(|n_min|, |n_max|)), thrusts in
N for a `fossen` vehicle. The weights come from the scenario's `[reward]` table
(sim/run/sections/reward.py::RewardSection), each replaced by a keyword given to the
environment; every weight is a number in [0, MAX_WEIGHT]. `alive` pays for every step the
vehicle stays in the water and clear: without it a reward of penalties only would make ending
an episode early at a wall the better bargain.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np
from pydantic import ValidationError

from sim.dynamics.kinematics import wrap_angle
from sim.errors import InputError
from sim.run.scenario import Scenario
from sim.run.sections.reward import MAX_REWARD_WEIGHT, RewardSection
from sim.tomlfile import input_error_from

# The reward's terms, in the order of `RewardSection`.
TERMS = tuple(RewardSection.model_fields)
# The largest weight, with its reason: sim/run/sections/reward.py.
MAX_WEIGHT = MAX_REWARD_WEIGHT


@dataclass(frozen=True)
class RewardWeights:
    """Each term's weight per vehicle: (N,) arrays named as `TERMS`."""

    alive: np.ndarray
    speed: np.ndarray
    position: np.ndarray
    depth: np.ndarray
    heading: np.ndarray
    effort: np.ndarray
    contact: np.ndarray
    margin: np.ndarray

    def of(self, i: int) -> dict[str, float]:
        """Vehicle i's weights by term."""
        return {name: float(getattr(self, name)[i]) for name in TERMS}

    @cached_property
    def tracking(self) -> np.ndarray:
        """(N, 3) the weights of the speed, depth and heading errors."""
        return np.column_stack([self.speed, self.depth, self.heading])


def reward_weights(scenarios: Sequence[Scenario], given: Mapping[str, Any] | None) -> RewardWeights:
    """Each scenario's `[reward]` with the weights `given` (a keyword of the environment)
    in place of its own. A key that is not a term, or a weight that is negative, above
    `MAX_WEIGHT`, NaN, infinite or not a number, is an `InputError` naming `reward.<key>`
    (a scenario file's own weights are checked when it is read)."""
    if given is None:
        given = {}
    if not isinstance(given, Mapping):
        raise InputError(
            None, "reward", f"must be a mapping of weights, got {type(given).__name__}"
        )
    for key in given:
        if not isinstance(key, str):
            raise InputError(None, "reward", f"keys must be strings, got {key!r}")
    rows = []
    for sc in scenarios:
        try:
            section = RewardSection.model_validate({**sc.reward.model_dump(), **given})
        except ValidationError as exc:
            err = input_error_from(exc, "", prefix=("reward",))
            raise InputError(None, err.key, err.detail) from None
        rows.append([getattr(section, name) for name in TERMS])
    table = np.array(rows, dtype=float).reshape(len(scenarios), len(TERMS))
    return RewardWeights(**{name: table[:, j].copy() for j, name in enumerate(TERMS)})


def tank_reward(
    w: RewardWeights,
    *,
    errors: np.ndarray,
    n: np.ndarray,
    n_scale: np.ndarray,
    contact: np.ndarray,
    margin: np.ndarray,
    position: np.ndarray | None = None,
) -> np.ndarray:
    """(N,) the reward of a step: the tracking errors (N, 3) [speed (m/s), depth (m), heading
    (rad, wrapped here)], the actuator commands n (N, K) held and their scales n_scale ((N,),
    one for all of a vehicle's thrusters, or (N, K), one each), whether it touched (contact,
    (N,) bool) in the step and whether the margin's penalty is due (margin, (N,) bool: inside
    a margin, or a margin broke where a broken one ends the episode), and the squared horizontal
    distance from the commanded position (position, (N,) m^2; None: no vehicle is told one).
    A term that does not apply to a vehicle is given as 0 (the caller's: Episodes)."""
    squared = errors * errors
    e_psi = wrap_angle(errors[:, 2])
    squared[:, 2] = e_psi * e_psi
    s = n / (n_scale[:, None] if n_scale.ndim == 1 else n_scale)
    effort = (s * s).sum(axis=1) / s.shape[1]  # the mean over the K thrusters
    tracking = (squared * w.tracking).sum(axis=1)
    if position is not None:
        # Apart from the speed, depth and heading sum, so that a batch told no position
        # rewards bit for bit as before the term existed.
        tracking = tracking + w.position * position
    return w.alive - tracking - w.effort * effort - w.contact * contact - w.margin * margin
