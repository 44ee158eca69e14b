"""A user's own controller: `[controller] type = "python"`, `entry = "FILE.py:NAME"` (a file
relative to the scenario) or `"package.module:NAME"`, with an optional `[controller.params]`
table. `NAME(spec)` (a `controllers.protocol.ControllerSpec`) returns the controller, which
the runner calls every control sample (controllers/protocol.py).

A scenario that names Python code runs that code, with the rights of whoever runs the
scenario: read a scenario's entry before running a scenario from someone else. A sweep's
identity holds the code's digest (`entry_digest`), so a resumed sweep whose controller changed
is refused.

Errors in the user's code are bad input where they can be known before the run (the file or
module is missing, it fails to import, NAME is missing, NAME(spec) raises or returns something
that is not callable: `InputError` naming `controller.entry`), and a `ControllerError` naming
the entry and the sample time during it (an exception, a wrong shape, a value that is not
finite): the runner stops the run there and keeps its partial log.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import sys
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

from controllers.protocol import Command, Controller, ControllerSpec, Measurement
from sim.errors import InputError, SimulationError, one_line
from sim.run.scenario import Scenario

_KEY = "controller.entry"


class ControllerError(SimulationError):
    """The controller failed at a sample: it raised, or returned what is not (N, 4) finite
    propeller speeds. `time_s` is the sample's time."""


def _split(entry: str) -> tuple[str, str]:
    where, sep, name = entry.rpartition(":")
    if not sep or not where or not name.isidentifier():
        raise ValueError(f"{entry!r} is not 'FILE.py:NAME' or 'package.module:NAME'")
    return where, name


def entry_source(scenario: Scenario) -> Path | None:
    """The file of a scenario's `[controller] entry` (its module's file for
    "package.module:NAME"), None without a Python controller or when it cannot be found."""
    c = scenario.controller
    if c is None or c.type != "python" or c.entry is None:
        return None
    where, _ = _split(c.entry)
    if where.endswith(".py"):
        path = scenario.resolve(where)
        return path if path.is_file() else None
    try:
        found = importlib.util.find_spec(where)
    except (ImportError, ValueError):
        return None
    origin = getattr(found, "origin", None)
    return Path(origin) if origin and Path(origin).is_file() else None


def entry_digest(scenario: Scenario) -> str | None:
    """sha256 of the code a scenario's Python controller runs (its entry's file), None
    without one."""
    path = entry_source(scenario)
    return None if path is None else hashlib.sha256(path.read_bytes()).hexdigest()


def _module(scenario: Scenario, where: str) -> ModuleType:
    if where.endswith(".py"):
        path = scenario.resolve(where)
        if not path.is_file():
            raise InputError(scenario.path, _KEY, f"{where}: no such file")
        digest = hashlib.sha256(str(path.resolve()).encode()).hexdigest()[:16]
        name = f"auvsim_user_controller_{digest}"
        spec = importlib.util.spec_from_file_location(name, path)
        if spec is None or spec.loader is None:
            raise InputError(scenario.path, _KEY, f"{where}: cannot be loaded as Python")
        module = importlib.util.module_from_spec(spec)
        # A fresh module each time: a run does not see what an earlier run left in it.
        sys.modules[name] = module
        try:
            spec.loader.exec_module(module)
        except Exception as exc:
            sys.modules.pop(name, None)
            raise InputError(
                scenario.path,
                _KEY,
                f"{where} failed to import: {type(exc).__name__}: {one_line(exc)}",
            ) from None
        return module
    try:
        return importlib.import_module(where)
    except Exception as exc:
        raise InputError(
            scenario.path, _KEY, f"{where} failed to import: {type(exc).__name__}: {one_line(exc)}"
        ) from None


def load_entry(scenario: Scenario, spec: ControllerSpec) -> Controller:
    """The controller `NAME(spec)` of the scenario's `[controller] entry`."""
    c = scenario.controller
    assert c is not None and c.entry is not None
    where, name = _split(c.entry)
    module = _module(scenario, where)
    factory = getattr(module, name, None)
    if factory is None:
        raise InputError(scenario.path, _KEY, f"{where} has no {name!r}")
    if not callable(factory):
        raise InputError(scenario.path, _KEY, f"{c.entry}: {name} is not callable")
    try:
        controller = factory(spec)
    except Exception as exc:
        raise InputError(
            scenario.path,
            _KEY,
            f"{c.entry}: {name}(spec) raised {type(exc).__name__}: {one_line(exc)}",
        ) from None
    if not callable(controller):
        raise InputError(
            scenario.path,
            _KEY,
            f"{c.entry}: {name}(spec) returned {type(controller).__name__}, not a controller "
            "(a callable controller(measurement, command))",
        )
    return controller


class UserController:
    """A user's controller with its output checked: each call's result must be (N, 4) finite
    propeller speeds (rev/s); anything else, or an exception, is a `ControllerError` naming
    the controller (`name`) and the sample time."""

    def __init__(self, controller: Controller, *, name: str, n_vehicles: int) -> None:
        self.controller = controller
        self.name = name
        self.n_vehicles = n_vehicles
        self._t = float("nan")  # the last call's sample time, for what logged() reports

    def _fail(self, t: float, what: str) -> ControllerError:
        return ControllerError(f"{self.name} {what}", time_s=t)

    def __call__(self, measurement: Measurement, command: Command) -> np.ndarray:
        t = self._t = float(measurement.t[0])
        try:
            out: Any = self.controller(measurement, command)
        except Exception as exc:
            raise self._fail(t, f"raised {type(exc).__name__}: {one_line(exc)}") from exc
        try:
            n = np.asarray(out, dtype=float)
        except (TypeError, ValueError):
            raise self._fail(
                t, f"returned {type(out).__name__}, not propeller speeds (N, 4) rev/s"
            ) from None
        shape = (self.n_vehicles, 4)
        if n.shape != shape:
            raise self._fail(t, f"returned shape {n.shape}, expected {shape} (rev/s)")
        if not np.isfinite(n).all():
            i, j = (int(v) for v in np.argwhere(~np.isfinite(n))[0])
            raise self._fail(t, f"returned {n[i, j]} for vehicle {i} thruster {j + 1}")
        return n

    def restart(self, which: np.ndarray) -> None:
        """The user's `restart(which)`; an exception is a `ControllerError` naming it."""
        try:
            self.controller.restart(np.asarray(which, dtype=int))  # type: ignore[attr-defined]
        except Exception as exc:
            what = f"restart raised {type(exc).__name__}: {one_line(exc)}"
            raise self._fail(self._t, what) from exc

    def logged(self) -> np.ndarray:
        values = np.asarray(self.controller.logged(), dtype=float)  # type: ignore[attr-defined]
        columns = self.controller.columns  # type: ignore[attr-defined]
        if values.shape != (self.n_vehicles, len(columns)):
            raise ControllerError(
                f"{self.name} logged shape {values.shape}, expected "
                f"{(self.n_vehicles, len(columns))} (its columns {', '.join(columns)})",
                time_s=self._t,
            )
        return values
