"""Running scenarios headless: `run_batch` runs N vehicles at once and returns a `RunResult`
each; `run_scenario` is a batch of one (one runner, not two).

The runner drives the loop of sim/run/loop.py with the scenarios' controller (or the
caller's): every sample it hands the controller the measurement and the command and holds
what it returns. A controller that fails stops the run: before the first sample's physics
that is bad input (nothing has run yet); later the run stops there with its partial log
(status "failed"). A user's code that raises `SystemExit` or any other `BaseException` has
failed too; only a real Ctrl-C or SIGTERM interrupts the run (sim/run/user_controller.py).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

from controllers.protocol import Controller
from sim.dynamics.vehicle import Vehicle
from sim.errors import InputError, marked_interrupts
from sim.run.loop import Loop
from sim.run.result import RunResult
from sim.run.scenario import Scenario
from sim.run.user_controller import ControllerError


def run_scenario(
    scenario: Scenario,
    *,
    controller: Controller | None = None,
    progress: Callable[[float, float], None] | None = None,
) -> RunResult:
    """Run a scenario to its end (or until it diverges) and return its trajectory.

    `controller` replaces the scenario's own (controllers/protocol.py). `progress(t,
    duration)` is called after every control sample."""
    return run_batch([scenario], controller=controller, progress=progress)[0]


def run_batch(
    scenarios: Sequence[Scenario],
    *,
    controller_vehicles: Sequence[Vehicle] | None = None,
    controller: Controller | None = None,
    progress: Callable[[float, float], None] | None = None,
) -> list[RunResult]:
    """Run N scenarios side by side, one vehicle each, and return their results in order.

    They must share the time grid, the basin and the kind of controller; anything else may
    differ (initial state, coefficients, weights, surface effects, sensors and seeds,
    commands). `controller_vehicles[i]` is the vehicle vehicle i's controller is designed for
    (default: as `[controller] design_vehicle` says: without the scenario's
    `[vehicle.perturbations]`, or with them). `controller` (one object for the N vehicles)
    replaces the scenarios' own. A vehicle that diverges stops there; the others go on."""
    # Ctrl-C raises a marked KeyboardInterrupt inside: one that a user's controller raises
    # itself is its failure (sim/run/user_controller.py).
    with marked_interrupts():
        loop = Loop(scenarios, controller_vehicles=controller_vehicles, controller=controller)
        drive = loop.control.controller
        duration = loop.grid.samples * loop.grid.control_dt_s
        while not loop.done:
            meas, cmd = loop.observe()
            # The call and the log of its own columns (in `act`) are the controller's.
            try:
                loop.act(drive(meas, cmd))
            except ControllerError as exc:
                if loop.k == 0:
                    raise InputError(
                        _entry_file(loop.given, controller), _entry_key(controller), str(exc)
                    ) from None
                loop.stop("failed", str(exc))
                break
            if progress is not None and not loop.done:
                progress(loop.t, duration)
        return loop.finish()


def _entry_file(scenarios: list[Scenario], controller: Controller | None) -> str | None:
    return None if controller is not None else scenarios[0].path


def _entry_key(controller: Controller | None) -> str:
    return "controller" if controller is not None else "controller.entry"
