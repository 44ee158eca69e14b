"""A part of the loop: one feature of a run, with named stages the loop calls in order.

Per control sample k (time t), for all N vehicles of a batch:

    begin(k, t)                    before the sample: the inputs that hold over it
    sense(k, t, meas)              the measurement, in the parts' order: truth in, readings out
    command(k, t, meas, cmd)       what the vehicles are told to hold
    (the controller)
    actuate(k, t, n_cmd) -> n      what the propellers do with the commands
    log() -> (N, len(columns))     the part's trajectory columns at this sample
    after_physics(k, steps)        the sample's physics steps, recorded

and once the loop ends, `finish(i, result) -> result` for each vehicle i: the part's records,
events and columns added to vehicle i's `RunResult`. Every stage is optional; the base does
nothing, so a part implements only the stages it has.
"""

from __future__ import annotations

import numpy as np

from controllers.protocol import Command, Measurement
from sim.run.result import RunResult
from sim.world.plant import Steps


class Part:
    """A feature of the loop; see the module's docstring for its stages."""

    # Trajectory columns logged every sample (`log`).
    columns: tuple[str, ...] = ()

    def begin(self, k: int, t: float) -> None:
        """Before sample k: set the inputs that hold over it."""

    def sense(self, k: int, t: float, meas: Measurement) -> None:
        """Turn the measurement buffer into what this part makes of it (in place)."""

    def command(self, k: int, t: float, meas: Measurement, cmd: Command) -> None:
        """Fill the command buffer (in place)."""

    def actuate(self, k: int, t: float, n_cmd: np.ndarray) -> np.ndarray:
        """The propeller commands (N, 4) as this part lets them act."""
        return n_cmd

    def log(self) -> np.ndarray:
        """(N, len(columns)) the values of `columns` at this sample."""
        raise NotImplementedError

    def after_physics(self, k: int, steps: Steps) -> None:
        """The physics steps of sample k, recorded."""

    def finish(self, i: int, result: RunResult) -> RunResult:
        """Vehicle i's result with this part's records, events and columns."""
        return result
