"""The paper's statements about a run, checked on its trajectory (`[[paper_checks]]`).

Each check gives its statement, the measured value, the bound, their `unit` and pass or fail;
the tank test's summary.json carries them as `paper_checks`. Speeds are in m/s, depths in m,
heading and roll in degrees (the units the paper states them in), saturation times in s.
`describe(check)` is the line `auvsim run` prints.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from sim.dynamics.kinematics import wrap_angle
from sim.run.result import RunResult
from sim.run.sections.paper_checks import PaperCheck

# A propeller is saturated when its speed is at a limit to within this (rev/s).
_SAT_TOL = 1e-9
# The unit of each signal's values, bounds and errors.
SIGNAL_UNITS = {
    "speed": "m/s",
    "depth": "m",
    "heading": "deg",
    "roll": "deg",
    "pitch": "deg",
    "position": "m",
}


def _command(result: RunResult, column: str) -> np.ndarray | None:
    """A command column, or None where the run has none (an open-loop run has no u_cmd: a
    statement about its speed itself still holds)."""
    try:
        return result.column(column)
    except (ValueError, KeyError):  # not among the run's columns
        return None


def _signal(result: RunResult, name: str) -> tuple[np.ndarray, np.ndarray | None]:
    """(value, command or None) in the statement units."""
    if name == "speed":
        return result.column("u"), _command(result, "u_cmd")
    if name == "depth":
        return result.column("z"), _command(result, "z_cmd")
    if name == "heading":
        psi_cmd = _command(result, "psi_cmd")
        return np.degrees(result.column("psi")), None if psi_cmd is None else np.degrees(psi_cmd)
    if name == "roll":
        return np.degrees(result.column("phi")), None
    if name == "pitch":
        return np.degrees(result.column("theta")), None
    if name == "position":
        return _horizontal_error(result), None
    raise ValueError(f"unknown signal {name!r}")


def _horizontal_error(result: RunResult) -> np.ndarray:
    """The horizontal distance from the commanded position (m), of a vehicle told one."""
    dx = result.column("x") - result.column("x_cmd")
    dy = result.column("y") - result.column("y_cmd")
    return np.hypot(dx, dy)


def _error(result: RunResult, name: str) -> np.ndarray:
    if name == "position":
        return _horizontal_error(result)
    value, cmd = _signal(result, name)
    if cmd is None:
        raise ValueError(f"the run has no command of its {name} to measure an error from")
    err = value - cmd
    return np.degrees(wrap_angle(np.radians(err))) if name == "heading" else err


def saturation_mask(result: RunResult) -> np.ndarray:
    """(rows, K) True where a propeller speed sits at n_min or n_max (a thrust at its
    thruster's least or greatest, for thrusters told a thrust), one column per thruster."""
    lo, hi = result.thruster_limits()
    n = np.stack([result.column(c) for c in result.actuator_columns], axis=1)
    return (np.abs(n - hi) < _SAT_TOL) | (np.abs(n - lo) < _SAT_TOL)


def longest_run(t: np.ndarray, mask: np.ndarray) -> tuple[float, float]:
    """Longest stretch where `mask` holds: (duration, start time); samples are intervals."""
    dt = float(np.median(np.diff(t))) if t.size > 1 else 0.0
    best, best_start, run, start = 0.0, math.nan, 0, 0
    for i, m in enumerate(mask):
        if m:
            if run == 0:
                start = i
            run += 1
            if run * dt > best:
                best, best_start = run * dt, float(t[start])
        else:
            run = 0
    return best, best_start


def _bounds(check: PaperCheck) -> dict[str, Any]:
    """The statement's bound, in the keys its kind reports."""
    if check.kind == "min_in_window":
        return {"range": list(check.range)}
    if check.kind == "mean_in_window":
        return {"target": check.target, "limit": check.limit}
    if check.kind == "all_saturated":
        return {"limit": check.min_duration_s}
    return {"limit": check.limit}


class CheckedStatement(dict):
    """One statement checked on a run: summary.json's entry (this dict, whose keys are the
    JSON's: `c["pass"]`, `c["measured"]`) with the same values as attributes: `passed`,
    `measured` (None where the run stopped before it applies), `limit`, `unit`,
    `statement`, `id`, and, where its kind has them, `range`, `target`, `t_s`, `start_s`,
    `note`. `as_dict()` is the plain JSON dict."""

    @property
    def passed(self) -> bool:
        return bool(self["pass"])

    @property
    def measured(self) -> float | None:
        return self["measured"]

    @property
    def limit(self) -> float | None:
        return self.get("limit")

    @property
    def unit(self) -> str:
        return self["unit"]

    @property
    def statement(self) -> str:
        return self["statement"]

    @property
    def id(self) -> str:
        return self["id"]

    @property
    def range(self) -> list[float] | None:
        return self.get("range")

    @property
    def target(self) -> float | None:
        return self.get("target")

    @property
    def t_s(self) -> float | None:
        return self.get("t_s")

    @property
    def start_s(self) -> float | None:
        return self.get("start_s")

    @property
    def note(self) -> str | None:
        return self.get("note")

    def as_dict(self) -> dict[str, Any]:
        """summary.json's form: a plain dict of JSON values."""
        return dict(self)

    def __repr__(self) -> str:
        verdict = "pass" if self.passed else "FAIL"
        return f"CheckedStatement({self.id!r}, {verdict}, measured={self.measured!r} {self.unit})"


def evaluate(check: PaperCheck, result: RunResult) -> CheckedStatement:
    """One statement on the run: its measured value, its bound and pass or fail. A run that
    stopped (diverged) before the statement's window or time has no value there: `measured` is
    None and the statement fails."""
    t = result.column("t")
    unit = "s" if check.kind == "all_saturated" else SIGNAL_UNITS[check.signal]
    out: dict[str, Any] = {"id": check.id, "statement": check.statement, "unit": unit}
    win = None
    if check.window_s is not None:
        a, b = check.window_s
        win = (t >= a - 1e-9) & (t <= b + 1e-9)
    reached = bool(win.any()) if win is not None else float(t[-1]) >= check.t_s - 1e-9
    if not reached:
        out.update(measured=None, **_bounds(check))
        out["note"] = f"the run stopped at t = {float(t[-1]):g} s, before the statement applies"
        out["pass"] = False
        return CheckedStatement(out)
    if check.kind == "max_error":
        measured = float(np.abs(_error(result, check.signal)[win]).max())
        ok = measured <= check.limit
        out.update(measured=measured, limit=check.limit)
    elif check.kind == "error_at":
        k = int(np.argmin(np.abs(t - check.t_s)))
        measured = float(abs(_error(result, check.signal)[k]))
        ok = measured <= check.limit
        out.update(measured=measured, limit=check.limit, t_s=float(t[k]))
    elif check.kind == "min_in_window":
        value, _ = _signal(result, check.signal)
        k = np.nonzero(win)[0][np.argmin(value[win])]
        measured = float(value[k])
        lo, hi = check.range
        ok = lo <= measured <= hi
        out.update(measured=measured, range=[lo, hi], t_s=float(t[k]))
    elif check.kind == "mean_in_window":
        value, _ = _signal(result, check.signal)
        measured = float(value[win].mean())
        ok = abs(measured - check.target) <= check.limit
        out.update(measured=measured, target=check.target, limit=check.limit)
    elif check.kind == "all_saturated":
        all_sat = saturation_mask(result).all(axis=1)
        # A row's propeller speeds hold until the next row: a saturated row is dt long.
        measured, start = longest_run(t[win], all_sat[win])
        ok = measured >= check.min_duration_s
        # start_s is None when the propellers were never all saturated together.
        start_s = None if math.isnan(start) else start
        out.update(measured=measured, limit=check.min_duration_s, start_s=start_s)
    else:  # pragma: no cover - the schema allows no other kind
        raise ValueError(check.kind)
    out["pass"] = bool(ok) and not result.partial
    return CheckedStatement(out)


def evaluate_all(result: RunResult) -> list[CheckedStatement]:
    return [evaluate(c, result) for c in result.scenario.paper_checks]


def describe(check: dict[str, Any]) -> str:
    """A checked statement on one line, every value with its unit: what `auvsim run` prints."""
    unit = check["unit"]
    if check["measured"] is None:
        measured = "measured none (not reached)"
    else:
        measured = f"measured {check['measured']:.4g} {unit}"
    if "t_s" in check:
        measured += f" at t = {check['t_s']:g} s"
    if "range" in check:
        lo, hi = check["range"]
        bound = f"range {lo:g} to {hi:g} {unit}"
    elif "target" in check:
        bound = f"target {check['target']:g} +- {check['limit']:g} {unit}"
    elif "start_s" in check:
        bound = f"at least {check['limit']:g} {unit}"
        if check["measured"] is not None and check["measured"] > 0:
            measured += f" from t = {check['start_s']:g} s"
    else:
        bound = f"limit {check['limit']:g} {unit}"
    verdict = "pass" if check["pass"] else "FAIL"
    return f"[{verdict}] {check['statement']}: {measured} ({bound})"


def normalised_margin(check: PaperCheck, measured: float | None) -> float:
    """How far a measured value is inside the statement's bound, in units of the bound: 1 is
    a perfect value for an error bound, 0 the bound itself, negative outside it (NaN: no
    value). Error bounds (`max_error`, `error_at`, `mean_in_window`): (limit - error) / limit;
    a range: the distance to its nearer end over its half-width; `all_saturated`: (measured -
    min_duration_s) / min_duration_s (over 1 s when min_duration_s is 0)."""
    if measured is None or not math.isfinite(measured):
        return math.nan
    if check.kind in ("max_error", "error_at"):
        return (check.limit - measured) / check.limit
    if check.kind == "mean_in_window":
        return (check.limit - abs(measured - check.target)) / check.limit
    if check.kind == "min_in_window":
        lo, hi = check.range
        return (
            min(measured - lo, hi - measured) / (0.5 * (hi - lo))
            if hi > lo
            else -abs(measured - lo)
        )
    scale = check.min_duration_s if check.min_duration_s else 1.0
    return (measured - check.min_duration_s) / scale
