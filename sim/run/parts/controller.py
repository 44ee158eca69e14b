"""The controller's share of the loop, as a part: the columns it logs (after the commands',
before the instruments'), what it did (its events: a change of design), where its designs
came from, and its restart. The call itself, `controller(measurement, command)`, is the
runner's (sim/run/runner.py), between the commands and the actuators; the controller is built
before the parts (sim/run/control.py::build_control), since the instruments and the faults
read what it is (its filters, its fault designs)."""

from __future__ import annotations

from typing import Any

import numpy as np

from sim.run.parts.base import Context, Part
from sim.run.result import RunResult


class ControllerPart(Part):
    """The part of `control` (sim/run/control.py::Control)."""

    def __init__(self, control: Any) -> None:
        self.control = control
        self.columns = tuple(control.columns)

    def log(self) -> np.ndarray:
        return self.control.logged()

    def restart(self, which: np.ndarray, seeds: np.ndarray) -> None:
        if self.control.restart is not None:
            self.control.restart(which, seeds)

    def finish(self, i: int, result: RunResult) -> RunResult:
        result.events = [*result.events, *self.control.events(i)]
        if self.control.provenance:
            result.designs = list(self.control.provenance[i])
        return result


def build(context: Context) -> ControllerPart:
    return ControllerPart(context.control)
