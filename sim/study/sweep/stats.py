"""What a sweep's table says: the pass rate of every check with its 95% Wilson interval, the
distribution of the minimum clearance to each boundary, the inputs most related to each
failure (Spearman rank correlation) and the worst run of each check.

The checks are the base scenario's `[[paper_checks]]` and one clearance check per boundary
that has a margin (`[checks]`): it passes when the run's minimum clearance to that boundary
is at least the margin and the run finished. A check's normalised margin is the paper
check's (`sim.run.paper_checks.normalised_margin`), or for a clearance (min - margin) /
margin (min - margin in metres when the margin is 0).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from sim.lazy import lazy_import
from sim.study.sweep.plan import SweepPlan

# scipy.stats and pyarrow take most of a second to import: only sweeps need them.
pa = lazy_import("pyarrow")
stats = lazy_import("scipy.stats")

# How many inputs each failing check lists, and the clearance quantiles reported.
_RELATED = 5
_QUANTILES = (0.01, 0.05, 0.25, 0.5, 0.75, 0.95)
_QUANTILE_KEYS = tuple(f"p{round(q * 100):02d}" for q in _QUANTILES)
_HISTOGRAM_BINS = 20
# A run's statuses (sim/run/result.py; `invalid`: it could not be built), counted in this order.
STATUSES = ("ok", "diverged", "failed", "invalid")


def wilson_interval(passed: int, runs: int, *, confidence: float = 0.95) -> tuple[float, float]:
    """The Wilson score interval of a pass rate `passed / runs` (scipy's `binomtest`)."""
    if runs <= 0:
        return (math.nan, math.nan)
    ci = stats.binomtest(passed, runs).proportion_ci(confidence_level=confidence, method="wilson")
    return float(ci.low), float(ci.high)


@dataclass(frozen=True)
class CheckColumns:
    """One check over the sweep: its value, pass and normalised margin per run."""

    id: str
    kind: str  # "paper" or "clearance"
    statement: str
    value: np.ndarray
    passed: np.ndarray
    margin: np.ndarray


def columns(table: pa.Table) -> dict[str, np.ndarray]:
    """The table as {column: numpy array}."""
    return {name: table.column(name).to_numpy(zero_copy_only=False) for name in table.column_names}


def check_columns(plan: SweepPlan, cols: dict[str, np.ndarray]) -> list[CheckColumns]:
    ok = cols["status"] == "ok"
    out = [
        CheckColumns(
            c.id,
            "paper",
            c.statement,
            cols[f"check.{c.id}.measured"].astype(float),
            cols[f"check.{c.id}.pass"].astype(bool),
            cols[f"check.{c.id}.margin"].astype(float),
        )
        for c in plan.checks
    ]
    for geom, margin in plan.margins().items():
        if margin is None:
            continue
        value = cols[f"clearance.{geom}.min_m"].astype(float)
        with np.errstate(invalid="ignore"):
            passed = ok & (value >= margin)
        with np.errstate(over="ignore"):  # a clearance near the largest float: an infinite margin
            norm = (value - margin) / margin if margin > 0 else value - margin
        out.append(
            CheckColumns(
                f"clearance.{geom}",
                "clearance",
                f"the hull keeps {margin:g} m from the {geom}",
                value,
                passed,
                norm,
            )
        )
    return out


def _input_columns(plan: SweepPlan, cols: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    out = {}
    for name in cols:
        if name.startswith("input.") and cols[name].dtype.kind in "biuf":
            out[name] = cols[name].astype(float)
    return out


def _constant(v: np.ndarray) -> bool:
    # max == min rather than np.ptp: the spread of finite values can overflow.
    return bool(v.max() == v.min())


def related_inputs(
    inputs: dict[str, np.ndarray], value: np.ndarray, *, top: int = _RELATED
) -> list[dict[str, Any]]:
    """The inputs ranked by |Spearman rho| against `value` (finite rows; constant inputs and
    fewer than three rows give none)."""
    ranked = []
    for name, x in inputs.items():
        keep = np.isfinite(x) & np.isfinite(value)
        if keep.sum() < 3 or _constant(x[keep]) or _constant(value[keep]):
            continue
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = stats.spearmanr(x[keep], value[keep])
        rho, p = float(res.statistic), float(res.pvalue)
        if math.isfinite(rho):
            ranked.append({"input": name, "spearman_rho": rho, "p_value": p})
    ranked.sort(key=lambda r: (-abs(r["spearman_rho"]), r["input"]))
    return ranked[:top]


def worst_run(check: CheckColumns, status: np.ndarray) -> int | None:
    """The run with the smallest normalised margin (a run that stopped before the check
    applies counts as the worst); runs that could not be built are left out."""
    margin = np.where(np.isnan(check.margin), -np.inf, check.margin)
    margin = np.where(status == "invalid", np.inf, margin)
    if not np.isfinite(margin).any() and not (margin == -np.inf).any():
        return None
    return int(np.argmin(margin))


def _unit(lo: float, hi: float) -> float:
    """1, or for finite values whose spread overflows a float (hi - lo beyond 1.8e308) a power
    of two that brings them within +-2: dividing by it is exact, so quantiles and bins taken in
    that unit and multiplied back are the values' own."""
    with np.errstate(over="ignore"):
        span = hi - lo
    if math.isfinite(span):
        return 1.0
    return math.ldexp(1.0, math.frexp(max(abs(lo), abs(hi)))[1] - 1)


def quantiles(v: np.ndarray, qs: Sequence[float]) -> list[float]:
    """`np.quantile` of finite values at `qs`, whatever their spread (`_unit`)."""
    unit = _unit(float(v.min()), float(v.max()))
    return [float(np.quantile(v / unit, q) * unit) for q in qs]


def histogram(v: np.ndarray, bins: int) -> tuple[np.ndarray, np.ndarray]:
    """Counts and edges of finite values in `bins` equal bins (`np.histogram`), whatever
    their spread: a spread too small for distinct edges (values equal to within a few ulps)
    is one bin from the least to the largest, a spread that overflows a float is binned in
    the unit of `_unit`."""
    lo, hi = float(v.min()), float(v.max())
    unit = _unit(lo, hi)
    try:
        counts, edges = np.histogram(v / unit, bins=bins)
    except ValueError:
        return np.array([v.size]), np.array([lo, hi])
    return counts, edges * unit


def _distribution(value: np.ndarray) -> dict[str, Any]:
    v = value[np.isfinite(value)]
    if v.size == 0:
        return {"runs": 0}
    out: dict[str, Any] = {"runs": int(v.size), "min": float(v.min()), "max": float(v.max())}
    out.update(zip(_QUANTILE_KEYS, quantiles(v, _QUANTILES), strict=True))
    counts, edges = histogram(v, _HISTOGRAM_BINS)
    out["histogram"] = {"edges": [float(e) for e in edges], "counts": [int(c) for c in counts]}
    return out


def _rate(passed: int, runs: int) -> dict[str, Any]:
    lo, hi = wilson_interval(passed, runs)
    return {
        "runs": runs,
        "count": passed,
        "rate": passed / runs if runs else math.nan,
        "wilson95": [lo, hi],
    }


def by_choice(plan: SweepPlan, cols: dict[str, np.ndarray]) -> dict[str, Any]:
    """For each axis that is a list of names or switches (`[navigation.fixes] values =
    ["lbl", "none"]`), the runs of each value apart: the probability of breaking a basin
    margin (any `[checks]` margin broken, or the run stopped) with its 95% Wilson interval,
    each check's pass rate and interval, each boundary's minimum clearance (quantiles) and,
    for a navigating base, the largest navigation error (quantiles). Runs that could not be
    built are left out. {} without such an axis."""
    status = cols["status"].astype(str)
    built = status != "invalid"
    held = cols["clearance.passed"].astype(bool) & (status == "ok")
    checks = check_columns(plan, cols)
    out: dict[str, Any] = {}
    for a in plan.axes:
        values = a.axis.values or ()
        if a.axis.kind != "choice" or not all(isinstance(v, (str, bool)) for v in values):
            continue
        column = cols[f"input.{a.name}"]
        groups: dict[str, Any] = {}
        for value in dict.fromkeys(values):
            sel = built & (column == value)
            runs = int(sel.sum())
            entry: dict[str, Any] = {
                "margin_broken": _rate(int((sel & ~held).sum()), runs),
                "checks": {c.id: _rate(int((sel & c.passed).sum()), runs) for c in checks},
                "clearance_m": {
                    g: _quantiles(cols[f"clearance.{g}.min_m"][sel].astype(float))
                    for g in plan.geoms
                },
            }
            if "navigation.max_error_m" in cols:
                entry["navigation_max_error_m"] = _quantiles(
                    cols["navigation.max_error_m"][sel].astype(float)
                )
            groups[json_key(value)] = entry
        out[f"input.{a.name}"] = groups
    return out


def json_key(value: Any) -> str:
    """A list value as a summary.json key: a name as it is, a switch as true / false."""
    if isinstance(value, bool):
        return "true" if value else "false"
    return str(value)


def _quantiles(value: np.ndarray) -> dict[str, Any]:
    v = value[np.isfinite(value)]
    if v.size == 0:
        return {"runs": 0}
    out: dict[str, Any] = {"runs": int(v.size), "min": float(v.min()), "max": float(v.max())}
    out.update(zip(_QUANTILE_KEYS, quantiles(v, _QUANTILES), strict=True))
    return out


def summarize(plan: SweepPlan, table: pa.Table) -> dict[str, Any]:
    """The content of summary.json (without the worst cases' files, which the writer adds)."""
    cols = columns(table)
    status = cols["status"].astype(str)
    runs = int(table.num_rows)
    inputs = _input_columns(plan, cols)
    checks_out = []
    for chk in check_columns(plan, cols):
        passed = int(chk.passed.sum())
        lo, hi = wilson_interval(passed, runs)
        entry: dict[str, Any] = {
            "id": chk.id,
            "kind": chk.kind,
            "statement": chk.statement,
            "runs": runs,
            "passed": passed,
            "pass_rate": passed / runs if runs else math.nan,
            "wilson95": [lo, hi],
            "value": _distribution(chk.value),
            "worst_run": worst_run(chk, status),
        }
        if passed < runs:
            entry["related_inputs"] = related_inputs(inputs, chk.value)
        checks_out.append(entry)
    margins = plan.margins()
    clearance = {
        g: {"margin_m": margins[g], **_distribution(cols[f"clearance.{g}.min_m"].astype(float))}
        for g in plan.geoms
    }
    for g, entry in clearance.items():
        m = margins[g]
        if m is not None:
            with np.errstate(invalid="ignore"):
                entry["below_margin"] = int((cols[f"clearance.{g}.min_m"] < m).sum())
    counts = {s: int((status == s).sum()) for s in STATUSES}
    # A status this list does not know is counted too: the counts sum to the total.
    counts.update({s: int((status == s).sum()) for s in sorted(set(status) - set(STATUSES))})
    out = {
        "schema": "auvsim.sweep-summary/1",
        "sweep": plan.describe(),
        "runs": {"total": runs, **counts},
        "checks": checks_out,
        "clearance": clearance,
        "contacts": {"runs_with_contact": int((cols["contacts"] > 0).sum())},
    }
    groups = by_choice(plan, cols)
    if groups:
        out["by_input"] = groups
    return out
