"""Tuning Q and R by repeated simulation, as the paper's authors did (section 6), or the PID
autopilot's gains, or the REMUS 100's depth-and-heading autopilot's, the same way.

`tune` searches the log10 of chosen LQ weights (by default every nonzero Q weight and R) or,
when the scenario's controller is the PID (`type = "pid"`, controllers/pid.py), of its gains
(by default every nonzero kp, ki and kd; the pitch limit only when named), or, for the
depth-and-heading autopilot (`type = "depth_heading"`, controllers/depth_heading.py), of its
gains as `depth_heading.<key>` (by default the depth loop's Kp_z, Kp_theta, Kd_theta,
Ki_theta, K_w and the heading law's lam, K_d, K_sigma, those > 0; any other gain of its
table when named), within `decades` of the scenario's own, maximising the smallest
normalised margin over the scenario's `[[paper_checks]]` (or `[[statements]]`;
`sim.run.paper_checks.normalised_margin`: 0 is a check's bound, positive inside it, so a
smallest margin >= 0 passes every check). The optimiser is scipy's `differential_evolution`
with `vectorized=True`: each generation is one call, run as one batch split over the
executor's parallel slots (the autopilot's: each run a batch of its own, since the vehicles
of a batch share its gains, sim/run/control.py). The first population is a Latin hypercube
with the scenario's own values as its first member. A run that diverges or cannot be built
scores `FAILED_MARGIN`. `budget` counts simulations, the first population included.

A user's Python controller (`type = "python"`, sim/run/user_controller.py) is searched over
the `[controller.params]` numbers its scenario's `[tune.params]` names (sim/run/sections/
tune.py), as `params.<key>`, within the bounds given there and on each one's scale (log10 of
the value, or the value itself), each member's values going into `[controller.params]`; each
run is a batch of its own (a batch's vehicles share one controller and its params).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from controllers.config import Q_KEYS
from controllers.depth_heading import SECTION as DEPTH_HEADING
from controllers.depth_heading import DepthHeadingGains, load_depth_heading_gains
from controllers.pid import GAIN_NAMES, PID_TABLES
from sim.errors import InputError
from sim.lazy import lazy_import
from sim.run.control import load_controller_config, load_pid_config, tuning_path
from sim.run.families.fossen import load_fossen_for
from sim.run.paper_checks import normalised_margin
from sim.run.runner import run_batch
from sim.run.scenario import Scenario, standalone_content, with_overrides
from sim.run.vehicle_files import vehicle_files
from sim.study.executors import Executor
from sim.study.sweep.chunks import Chunk, run_chunk

# scipy.optimize and scipy.stats take most of a second to import: only tuning needs them.
optimize = lazy_import("scipy.optimize")
stats = lazy_import("scipy.stats")

WEIGHT_NAMES = (*(f"Q.{k}" for k in Q_KEYS), "R.uT")
# The PID's values a search may vary: its gains (the default, those > 0) and its pitch limit.
PID_NAMES = (*GAIN_NAMES, "depth.pitch_limit")
# The depth-and-heading autopilot's values a search may vary: every number of its table but
# the propeller's command (a constant passed through, which `[controller] propeller_rps`
# overrides), and those searched by default: the depth loop's gains and the heading law's.
DEPTH_HEADING_NAMES = tuple(
    f"{DEPTH_HEADING}.{f.name}"
    for f in dataclasses.fields(DepthHeadingGains)
    if f.name not in ("propeller_rps", "actuators", "provenance")
)
DEPTH_HEADING_GAINS = tuple(
    f"{DEPTH_HEADING}.{k}"
    for k in ("Kp_z", "Kp_theta", "Kd_theta", "Ki_theta", "K_w", "lam", "K_d", "K_sigma")
)
# What a search without `--weights` covers (those > 0), by controller type.
DEFAULT_NAMES = {"lq": WEIGHT_NAMES, "pid": GAIN_NAMES, "depth_heading": DEPTH_HEADING_GAINS}
# The [controller] table of a Python controller's values: its `params`, searched by name.
PARAMS = "params"
# The [controller] tables the searched values go in, by controller type.
TABLES = {
    "lq": ("Q", "R"),
    "pid": PID_TABLES,
    "depth_heading": (DEPTH_HEADING,),
    "python": (PARAMS,),
}
# The score of a run that diverged or could not be built, and the floor of any margin.
FAILED_MARGIN = -1000.0
# Where a PID scenario with every gain 0 is said to have nothing to search.
_GAINS_KEY = "controller.gains"
# Differential evolution needs at least this many members.
MIN_POPULATION = 5
# The widest search: a weight within this many decades of its start (10^±20 keeps every
# weight, its square and the Riccati solution far inside float64; beyond, the design is
# numerically meaningless).
MAX_DECADES = 20.0


@dataclass
class TuneResult:
    """What the search found: the weights (their names, start, bounds and best values), the
    best run's smallest margin and outputs, and each generation's progress."""

    scenario: Scenario
    names: tuple[str, ...]
    start: dict[str, float]
    bounds: dict[str, tuple[float, float]]
    best: dict[str, float]
    best_margin: float
    best_outputs: dict[str, Any]
    budget: int
    population: int
    seed: int
    decades: float
    evaluations: int = 0
    # The smallest margin of the scenario's own weights (the first population's first member).
    start_margin: float = math.nan
    history: list[dict[str, Any]] = field(default_factory=list)
    message: str = ""
    # The paper checks measured on a run with the best weights (`verify`), each with its
    # normalised margin, and that run's status.
    checks: list[dict[str, Any]] = field(default_factory=list)
    check_status: str = ""
    # What `sim.outputs.tune_files.write_tune` wrote (tune.json's content), once written.
    summary: dict[str, Any] | None = None
    # The controller tuned: "lq" (Q and R), "pid" or "depth_heading" (their gains), "python"
    # (a user's controller: the [controller.params] its [tune.params] names).
    controller: str = "lq"
    # Each name's scale: "log" (searched as log10 of the value) or "linear".
    scales: dict[str, str] = field(default_factory=dict)

    @property
    def passed(self) -> bool:
        """Every paper check passes on the run with the best weights."""
        if self.check_status:
            return self.check_status == "ok" and all(c["pass"] for c in self.checks)
        return self.best_margin >= 0.0 and self.best_outputs.get("status") == "ok"

    def weights(self) -> dict[str, dict[str, float]]:
        """The best Q and R tables (the PID: its gains' tables; the autopilot: its
        `depth_heading` table's gains): the tuned values, the others as the scenario had
        them."""
        out: dict[str, dict[str, float]] = {t: {} for t in TABLES[self.controller]}
        for name, value in {**self.start, **self.best}.items():
            table, key = name.split(".", 1)
            out[table][key] = value
        return out


def smallest_margin(scenario: Scenario, outputs: dict[str, Any]) -> float:
    """The score of one run: its smallest normalised paper-check margin."""
    if outputs["status"] != "ok":
        return FAILED_MARGIN
    margins = [outputs[f"check.{c.id}.margin"] for c in scenario.paper_checks]
    if any(not math.isfinite(m) for m in margins):
        return FAILED_MARGIN
    return max(FAILED_MARGIN, min(margins))


def _names(
    scenario: Scenario,
    start: dict[str, float],
    weights: Sequence[str] | None,
    *,
    default: Sequence[str] = WEIGHT_NAMES,
    what: str = "weight",
    nothing_key: str = "controller.weights",
    zero_at: Callable[[str], tuple[str | Path | None, str]] | None = None,
) -> list[str]:
    """The names searched: `weights` checked against `start`, else the `default` ones > 0.
    `zero_at(name)`: the file and key that gave a value 0 (default: the scenario's
    `controller.<name>`)."""
    if weights is None:
        names = [n for n in default if start[n] > 0.0]
        if not names:
            # The PID's gains file and its [controller.<table>] overrides can give every gain
            # 0 (the LQ's R.uT is > 0 by the weights file's rule).
            raise InputError(
                scenario.path,
                nothing_key,
                f"nothing to search: every {what} ({', '.join(default)}) is 0, and a search "
                f"in log space needs a {what} > 0",
            )
        return names
    names = list(dict.fromkeys(weights))
    if not names:
        raise InputError(None, "--weights", f"names no {what}")
    for n in names:
        if n not in start:
            raise InputError(None, "--weights", f"unknown {what} {n!r} (known: {', '.join(start)})")
        if not start[n] > 0.0:
            where, key = (scenario.path, f"controller.{n}") if zero_at is None else zero_at(n)
            raise InputError(where, key, f"is 0: a search in log space needs a {what} > 0")
    return names


def default_names(result: TuneResult) -> tuple[str, ...]:
    """What a search of `result`'s controller and start covers without `--weights`."""
    if result.controller == "python":
        return tuple(f"{PARAMS}.{k}" for k in result.scenario.tune.params)
    return tuple(n for n in DEFAULT_NAMES[result.controller] if result.start[n] > 0.0)


def depth_heading_tuning(scenario: Scenario) -> tuple[Path, DepthHeadingGains]:
    """The autopilot's tuning file for the scenario (`[controller] tuning`, else the vehicle
    folder's controllers.toml) and its gains with the scenario's `[controller.depth_heading]`,
    as a run of it reads them."""
    if vehicle_files(scenario).family != "fossen":
        raise InputError(
            scenario.path,
            "controller.type",
            '"depth_heading" steers with fins: the vehicle is not of the fossen family',
        )
    path = tuning_path(scenario, load_fossen_for(scenario))
    overrides = dict(scenario.controller.depth_heading)
    return path, load_depth_heading_gains(path, overrides, overrides_source=scenario.path)


def _depth_heading_start(
    scenario: Scenario,
) -> tuple[dict[str, float], Callable[[str], tuple[str | Path | None, str]]]:
    """The autopilot's searchable gains as the scenario has them, and where each was given:
    the scenario's `[controller.depth_heading]`, else the tuning file."""
    path, gains = depth_heading_tuning(scenario)
    start = {n: float(getattr(gains, n.split(".", 1)[1])) for n in DEPTH_HEADING_NAMES}
    given = scenario.controller.depth_heading

    def zero_at(name: str) -> tuple[str | Path | None, str]:
        key = name.split(".", 1)[1]
        return (scenario.path, f"controller.{name}") if key in given else (path, name)

    return start, zero_at


def _python_names(scenario: Scenario, weights: Sequence[str] | None) -> list[str]:
    """A Python controller's names searched: `weights` (each `params.<key>` of its
    `[tune.params]`), else every one [tune.params] names."""
    if scenario.tune is None:
        raise InputError(
            scenario.path,
            "tune.params",
            'missing: tuning a type = "python" controller needs the bounds of the '
            "[controller.params] it searches",
        )
    known = [f"{PARAMS}.{k}" for k in scenario.tune.params]
    if weights is None:
        return known
    names = list(dict.fromkeys(weights))
    if not names:
        raise InputError(None, "--weights", "names no param")
    for n in names:
        if n not in known:
            raise InputError(
                None, "--weights", f"unknown param {n!r} (its [tune.params]: {', '.join(known)})"
            )
    return names


def tune(
    scenario: Scenario,
    *,
    executor: Executor,
    budget: int,
    weights: Sequence[str] | None = None,
    decades: float = 2.0,
    population: int | None = None,
    seed: int = 0,
    target_margin: float | None = None,
    progress: Callable[[dict[str, Any]], None] | None = None,
) -> TuneResult:
    """Search the weights; `progress(entry)` after each generation (its history entry).
    With `target_margin`, the search stops once the best smallest margin reaches it."""
    if not scenario.paper_checks:
        raise InputError(
            scenario.path, "paper_checks", "tune maximises the [[paper_checks]] margins: none given"
        )
    kind = None if scenario.controller is None else scenario.controller.type
    if kind not in TABLES:
        raise InputError(
            scenario.path,
            "controller",
            'tune needs the LQ [controller] (type = "lq") or the PID (type = "pid") or the '
            'depth-and-heading autopilot (type = "depth_heading") or a Python controller '
            '(type = "python") with its [tune.params]',
        )
    if not 0 < decades <= MAX_DECADES:
        raise InputError(
            None,
            "--decades",
            f"must be in (0, {MAX_DECADES:g}] (a weight's search range, in decades of its "
            f"start), got {decades}",
        )
    if target_margin is not None and not math.isfinite(target_margin):
        raise InputError(None, "--target-margin", f"must be a finite number, got {target_margin}")
    if kind == "pid":
        gains = load_pid_config(scenario).config
        start = {n: gains.value(n) for n in PID_NAMES}
        names = _names(
            scenario, start, weights, default=GAIN_NAMES, what="gain", nothing_key=_GAINS_KEY
        )
    elif kind == "depth_heading":
        start, zero_at = _depth_heading_start(scenario)
        names = _names(
            scenario,
            start,
            weights,
            default=DEPTH_HEADING_GAINS,
            what="gain",
            nothing_key=f"controller.{DEPTH_HEADING}",
            zero_at=zero_at,
        )
    elif kind == "python":
        names = _python_names(scenario, weights)
        # The section's check holds each searched value a number of [controller.params].
        start = {n: float(scenario.controller.params[n.split(".", 1)[1]]) for n in names}
    else:
        config = load_controller_config(scenario).config
        start = {f"Q.{k}": float(getattr(config.Q, k)) for k in Q_KEYS}
        start["R.uT"] = float(config.R.uT)
        names = _names(scenario, start, weights)
    d = len(names)
    size = population if population is not None else max(2 * d, 6)
    if size < MIN_POPULATION:
        raise InputError(None, "--population", f"must be at least {MIN_POPULATION}, got {size}")
    if budget < size:
        raise InputError(
            None, "--budget", f"must be at least the population ({size}), got {budget}"
        )
    if kind == "python":
        given = {n: scenario.tune.params[n.split(".", 1)[1]] for n in names}
        scales = {n: b.scale for n, b in given.items()}
        x0 = np.array([_to_search(start[n], scales[n]) for n in names])
        lo = np.array([_to_search(given[n].low, scales[n]) for n in names])
        hi = np.array([_to_search(given[n].high, scales[n]) for n in names])
        # As the scenario gives them (10**log10(b) need not be b).
        bounds = {n: (given[n].low, given[n].high) for n in names}
    else:
        scales = dict.fromkeys(names, "log")
        x0 = np.log10([start[n] for n in names])
        lo, hi = x0 - decades, x0 + decades
        bounds = {n: (float(10**a), float(10**b)) for n, a, b in zip(names, lo, hi, strict=True)}
    init = lo + stats.qmc.LatinHypercube(d, rng=np.random.default_rng(seed)).random(size) * (
        hi - lo
    )
    init[0] = x0
    result = TuneResult(
        scenario=scenario,
        names=tuple(names),
        start=start,
        bounds=bounds,
        best={n: start[n] for n in names},
        best_margin=-math.inf,
        best_outputs={},
        budget=budget,
        population=size,
        seed=seed,
        decades=decades,
        controller=kind,
        scales=scales,
    )
    content = standalone_content(scenario)
    folder = str(Path(scenario.path).parent)

    def evaluate(x: np.ndarray) -> np.ndarray:
        members = np.atleast_2d(x.T)  # (S, d)
        runs = []
        for j, member in enumerate(members):
            values = {n: _from_search(v, scales[n]) for n, v in zip(names, member, strict=True)}
            tables: dict[str, Any] = {t: {} for t in ("Q", "R")} if kind == "lq" else {}
            for n, v in values.items():
                table, key = n.split(".", 1)
                tables.setdefault(table, {})[key] = v
            over = {"controller": tables}
            runs.append((j, f"{scenario.name}_tune_{result.evaluations + j:05d}", over, values))
        batched = kind not in ("depth_heading", "python")
        outputs = _run_generation(content, folder, runs, executor, batched=batched)
        scores = np.array([smallest_margin(scenario, o) for o in outputs])
        if result.evaluations == 0:
            result.start_margin = float(scores[0])
        k = int(np.argmax(scores))
        if scores[k] > result.best_margin:
            result.best_margin, result.best, result.best_outputs = (
                float(scores[k]),
                runs[k][3],
                outputs[k],
            )
        result.evaluations += len(runs)
        real = scores[scores > FAILED_MARGIN]
        entry = {
            "generation": len(result.history),
            "evaluations": result.evaluations,
            "best": result.best_margin,
            "generation_best": float(scores.max()),
            "generation_median": float(np.median(real)) if real.size else math.nan,
            "failed_runs": int((scores <= FAILED_MARGIN).sum()),
        }
        result.history.append(entry)
        if progress is not None:
            progress(entry)
        return -scores

    def stop(intermediate_result: Any) -> bool:
        return target_margin is not None and result.best_margin >= target_margin

    res = optimize.differential_evolution(
        evaluate,
        bounds=list(zip(lo, hi, strict=True)),
        init=init,
        maxiter=budget // size - 1,
        vectorized=True,
        updating="deferred",
        polish=False,
        tol=0.0,
        atol=0.0,
        rng=np.random.default_rng(seed),
        callback=stop,
    )
    result.message = str(res.message)
    verify(result)
    return result


def _to_search(value: float, scale: str) -> float:
    """A value as the search sees it: its log10 on the log scale."""
    return float(np.log10(value)) if scale == "log" else float(value)


def _from_search(x: float, scale: str) -> float:
    """A point of the search as the value it stands for."""
    return float(10.0**x) if scale == "log" else float(x)


def weights_overrides(result: TuneResult) -> dict[str, Any]:
    """The scenario tables that give its controller the best weights: every Q and R weight
    (the PID: every gain), the tuned ones and the others as the scenario had them (what the
    written file holds)."""
    return {"controller": result.weights()}


def verify(result: TuneResult) -> None:
    """Run the scenario with the best weights and keep its paper checks with their margins
    (what tune.json reports; a run of the written weights file measures the same)."""
    scenario = with_overrides(result.scenario, weights_overrides(result))
    check = run_batch([scenario])[0]
    by_id = {c.id: c for c in result.scenario.paper_checks}
    result.checks = [
        {**c, "margin": normalised_margin(by_id[c["id"]], c["measured"])}
        for c in check.paper_checks or []
    ]
    result.check_status = check.status


def _run_generation(
    content: dict[str, Any],
    folder: str,
    runs: list[tuple[int, str, dict[str, Any], dict[str, float]]],
    executor: Executor,
    *,
    batched: bool = True,
) -> list[dict[str, Any]]:
    """One generation's runs as one batch, split over the executor's parallel slots (not
    `batched`: each run a batch of its own)."""
    size = math.ceil(len(runs) / max(1, executor.slots)) if batched else 1
    chunks = [
        Chunk(content, folder, tuple((j, name, over) for j, name, over, _ in runs[k : k + size]))
        for k in range(0, len(runs), size)
    ]
    outputs: list[Any] = [None] * len(chunks)

    def take(i: int, out: list[dict[str, Any]]) -> None:
        outputs[i] = out

    executor.run(run_chunk, chunks, take)
    return [o for part in outputs for o in part]
