"""Sweeps: N variants of a base scenario, sampled, run in chunks, one table row each.

`plan_sweep(spec)` resolves the sweep's axes against its base scenario (coefficient names,
nominal values, the supports that must keep masses and inertias positive), samples the unit
cube (grid, random, Latin hypercube or Sobol from `scipy.stats.qmc`), maps each axis through
its distribution and mode, and gives every run its scenario overrides: `[vehicle.perturbations]`,
`[initial]`, `[controller.Q]`/`[controller.R]`, `[surface]`, `[run] seed`. A run is the base
merged with its overrides exactly as a scenario file that `extends` the base, so each run can
be written out and rerun alone.

`SweepPlan.chunks` cuts the runs into `Chunk`s, each evaluated as one batch by
`sim.study.sweep.chunks.run_chunk`.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import ValidationError

from sim.dynamics.params import VehicleParams
from sim.dynamics.vehicle import physical_problem
from sim.errors import InputError
from sim.lazy import lazy_import
from sim.run.families import family_of
from sim.run.loop import Loop
from sim.run.perturbed import plant_scenario
from sim.run.scenario import (
    Scenario,
    load_scenario,
    standalone_content,
    with_overrides,
)
from sim.run.sections.paper_checks import PaperCheck
from sim.run.setup import load_vehicle_for, margins_of
from sim.run.user_controller import entry_digest
from sim.study.sweep.axes import AxisPlan, resolve_axes
from sim.study.sweep.chunks import NAVIGATION_OUTPUTS, Chunk, run_scenario_of
from sim.study.sweep.spec import MAX_RUNS, NavigationAxes, SweepSpec
from sim.world.tank import SURFACE, WORLD_GEOMS

# scipy.stats and pyarrow take most of a second to import: only sweeps need them.
pa = lazy_import("pyarrow")
stats = lazy_import("scipy.stats")
# How often (in runs) the check of every run reports its progress.
CHECK_REPORT_EVERY = 1000


# --- sampling -------------------------------------------------------------------------------------
def unit_samples(spec: SweepSpec, axes: Sequence[AxisPlan]) -> np.ndarray:
    """(n, d) points of the unit cube, one row per run, one column per axis.

    grid: every combination of each axis's levels, the last axis fastest (a continuous axis's
    L levels at j/(L-1), its ends included; a list's K values at (j+1/2)/K); random: uniform
    draws; lhs: a Latin hypercube (one point in each of n strata per axis); sobol: a scrambled
    Sobol sequence. All are seeded by `[sampling] seed`."""
    s = spec.sampling
    d = len(axes)
    if s.method == "grid":
        cols = []
        for a in axes:
            if a.axis.kind == "choice":
                k = len(a.axis.values or ())
                cols.append((np.arange(k) + 0.5) / k)
            else:
                L = a.axis.levels or s.levels
                cols.append(np.array([0.5]) if L == 1 else np.arange(L) / (L - 1))
        size = math.prod(len(c) for c in cols)
        if size > MAX_RUNS:
            raise InputError(
                spec.path, "sampling.levels", f"the grid has {size} runs (> {MAX_RUNS})"
            )
        return np.array(list(itertools.product(*cols)), dtype=float).reshape(size, d)
    n = int(s.n or 0)
    if d == 0:
        return np.zeros((n, 0))
    if s.method == "random":
        return np.random.default_rng(s.seed).random((n, d))
    if s.method == "lhs":
        return stats.qmc.LatinHypercube(d, rng=np.random.default_rng(s.seed)).random(n)
    return stats.qmc.Sobol(d, scramble=True, rng=np.random.default_rng(s.seed)).random(n)


def run_seed(seed: int, index: int) -> int:
    """Run `index`'s `[run] seed` under `run_seed = "per_run"` (independent of the chunking)."""
    return int(np.random.SeedSequence([seed, index]).generate_state(1)[0])


# --- the plan -------------------------------------------------------------------------------------
@dataclass
class SweepPlan:
    """A sweep resolved against its base: the axes, each run's inputs and overrides."""

    spec: SweepSpec
    base: Scenario
    content: dict[str, Any]
    axes: list[AxisPlan]
    unit: np.ndarray
    inputs: dict[str, list[Any]] = field(default_factory=dict)
    # What the base was given beyond its file (`auvsim sweep --set`), as a variant holds it.
    base_overrides: dict[str, Any] = field(default_factory=dict)

    @property
    def n(self) -> int:
        return int(self.unit.shape[0])

    @property
    def checks(self) -> list[PaperCheck]:
        return list(self.base.paper_checks)

    @property
    def geoms(self) -> list[str]:
        return list(WORLD_GEOMS) if self.base.basin.is_basin else [SURFACE]

    def margins(self) -> dict[str, float | None]:
        """Each boundary's clearance margin (m) from the base's `[checks]`."""
        m = margins_of(self.base)
        return {g: m.for_geom(g)[0] for g in self.geoms}

    def run_name(self, i: int) -> str:
        return f"{self.spec.name}_{i:05d}"

    def run_inputs(self, i: int) -> dict[str, Any]:
        return {name: values[i] for name, values in self.inputs.items()}

    def overrides(self, i: int) -> dict[str, Any]:
        """Run i's tables over the base: what its scenario file holds besides `extends`."""
        out: dict[str, Any] = {}
        for a in self.axes:
            _put(out, a.target, self.inputs[f"input.{a.name}"][i])
        if "input.run.seed" in self.inputs:
            _put(out, ("run", "seed"), self.inputs["input.run.seed"][i])
        if self.spec.controller_model == "perturbed" and self.base.controller is not None:
            _put(out, ("controller", "design_vehicle"), "perturbed")
        return out

    def scenario(self, i: int) -> Scenario:
        """Run i's scenario, parsed as its file (`extends` the base) would be."""
        return run_scenario_of(self.content, self.folder, self.run_name(i), self.overrides(i))

    @property
    def folder(self) -> str:
        return str(Path(self.base.path).parent)

    def chunks(self, size: int, skip: set[int] | frozenset[int] = frozenset()) -> list[Chunk]:
        """The runs not in `skip`, in index order, in chunks of at most `size`."""
        todo = [i for i in range(self.n) if i not in skip]
        return [
            Chunk(
                self.content,
                self.folder,
                tuple((i, self.run_name(i), self.overrides(i)) for i in todo[k : k + size]),
            )
            for k in range(0, len(todo), size)
        ]

    def row(self, i: int, outputs: dict[str, Any]) -> dict[str, Any]:
        return {"run": i, **self.run_inputs(i), **outputs}

    def schema(self) -> pa.Schema:
        """The columns of results.parquet, in order."""
        fields = [pa.field("run", pa.int64())]
        fields += [pa.field(f"input.{a.name}", a.arrow_type()) for a in self.axes]
        if "input.run.seed" in self.inputs:
            fields.append(pa.field("input.run.seed", pa.int64()))
        fields += [
            pa.field("status", pa.string()),
            pa.field("message", pa.string()),
            pa.field("steps", pa.int64()),
            pa.field("t_end_s", pa.float64()),
        ]
        for c in self.checks:
            fields += [
                pa.field(f"check.{c.id}.measured", pa.float64()),
                pa.field(f"check.{c.id}.pass", pa.bool_()),
                pa.field(f"check.{c.id}.margin", pa.float64()),
            ]
        fields += [pa.field(f"clearance.{g}.min_m", pa.float64()) for g in self.geoms]
        fields += [
            pa.field("clearance.passed", pa.bool_()),
            pa.field("contacts", pa.int64()),
            pa.field("saturated_s", pa.float64()),
            pa.field("all_saturated_s", pa.float64()),
        ]
        if self.base.navigation is not None:
            fields += [pa.field(f"navigation.{k}", pa.float64()) for k in NAVIGATION_OUTPUTS]
        return pa.schema(fields)

    def table(self, rows: Sequence[dict[str, Any]]) -> pa.Table:
        """The rows as a table sorted by run index."""
        return pa.Table.from_pylist(sorted(rows, key=lambda r: r["run"]), schema=self.schema())

    def spec_hash(self) -> str:
        """A digest of everything that decides the runs (for `--resume`): the sweep, its
        base's content and the code of a Python controller the base names."""
        spec = self.spec.model_dump(mode="json", exclude={"path"})
        # Tables added to the schema later leave the digest of a sweep without them as it was.
        for key, empty in (("sensors", {}), ("navigation", NavigationAxes().model_dump())):
            if spec.get(key) == empty:
                spec.pop(key)
        data = [spec, self.content]
        code = entry_digest(self.base)
        if code is not None:
            data.append(code)
        return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()[:24]

    def describe(self) -> dict[str, Any]:
        s = self.spec
        given = {"overrides": self.base_overrides} if self.base_overrides else {}
        return {
            "name": s.name,
            "file": s.path,
            "base": self.base.path,
            "method": s.sampling.method,
            "n": self.n,
            "seed": s.sampling.seed,
            "run_seed": s.sampling.run_seed,
            "controller_model": s.controller_model,
            "axes": [a.describe() for a in self.axes],
            **given,
            "spec_hash": self.spec_hash(),
        }


def _put(out: dict[str, Any], target: tuple[str, ...], value: Any) -> None:
    for key in target[:-1]:
        out = out.setdefault(key, {})
    out[target[-1]] = value


def plan_sweep(
    spec: SweepSpec,
    *,
    checking: Callable[[int, int], None] | None = None,
    overrides: dict[str, Any] | None = None,
) -> SweepPlan:
    """Resolve a sweep against its base scenario (with `overrides`, `with_overrides`) and
    sample it. Bad input (an unknown coefficient, a spread that can make a mass or an inertia
    non-positive, a run that is not a valid scenario) is an `InputError` naming the key.
    `checking(done, total)` as the runs are checked (`check_runs`)."""
    base = load_scenario(spec.resolve(spec.base))
    if overrides:
        base = with_overrides(base, overrides)
    # What a run refuses before its first sample (the controller's weights or gains, the
    # instruments, faults against the vehicle) is refused for the base before any run, not
    # found in every run: the base's own loop, built and not stepped.
    Loop([base])
    axes = resolve_axes(spec, base)
    unit = unit_samples(spec, axes)
    if unit.shape[0] == 0:
        raise InputError(spec.path, "sampling.n", "the sweep has no runs")
    inputs = {f"input.{a.name}": a.values(unit[:, j]) for j, a in enumerate(axes)}
    if spec.sampling.run_seed == "per_run":
        inputs["input.run.seed"] = [run_seed(spec.sampling.seed, i) for i in range(len(unit))]
    content = standalone_content(base)
    plan = SweepPlan(spec, base, content, axes, unit, inputs, dict(overrides or {}))
    check_runs(plan, checking=checking)
    return plan


def check_runs(plan: SweepPlan, *, checking: Callable[[int, int], None] | None = None) -> int:
    """Every run must be a valid scenario, and its perturbed vehicle one, before any runs: an
    `InputError` naming the first run that is not. A run is its overrides over the base (its
    name aside), so each distinct set of overrides is checked once: a sweep whose axes are all
    lists (and whose runs share the base's seed) repeats them; with a continuous axis or
    per-run seeds every run is its own. The base's own loop was built once already.
    `checking(done, total)` every `CHECK_REPORT_EVERY` runs and at the end. Returns the
    number of runs checked."""
    # The paper's coefficients, which a run's [vehicle.perturbations] change (a fossen
    # vehicle has none: its sources are whole sets, each checked as its vehicle file loads).
    paper = family_of(plan.base).name == "jun2005"
    nominal = (
        load_vehicle_for(plant_scenario(plan.base)).params.model_dump(by_alias=False)
        if paper
        else {}
    )
    repeats = "input.run.seed" not in plan.inputs and all(
        a.axis.kind == "choice" for a in plan.axes
    )
    seen: set[str] = set()
    checked = 0
    for i in range(plan.n):
        over = plan.overrides(i)
        key = json.dumps(over, sort_keys=True) if repeats else None
        if key is None or key not in seen:
            if key is not None:
                seen.add(key)
            checked += 1
            try:
                run_scenario_of(plan.content, plan.folder, plan.run_name(i), over)
            except InputError as exc:
                raise InputError(
                    plan.spec.path, exc.key, f"run {i} is not a valid scenario: {exc.detail}"
                ) from None
            if paper:
                _check_physical(plan, i, over, nominal)
        if checking is not None and ((i + 1) % CHECK_REPORT_EVERY == 0 or i + 1 == plan.n):
            checking(i + 1, plan.n)
    return checked


def _check_physical(plan: SweepPlan, i: int, over: dict[str, Any], nominal: dict[str, Any]) -> None:
    """Run i's perturbed vehicle must be one (the coefficient schema, then `physical_problem`:
    M positive definite): its perturbations over the base's vehicle (`nominal`, dumped),
    applied together as the run applies them, in one validation."""
    perturbations = over.get("vehicle", {}).get("perturbations", {})
    if not perturbations:
        return
    data = {k: {**v, **perturbations[k]} if k in perturbations else v for k, v in nominal.items()}
    try:
        params = VehicleParams.model_validate(data)
    except ValidationError as exc:
        err = exc.errors(include_url=False)[0]
        where = ".".join(str(p) for p in err.get("loc", ()))
        message = str(err.get("msg", "invalid value")).removeprefix("Value error, ")
        raise InputError(plan.spec.path, "coefficients", f"run {i}: {where}: {message}") from None
    problem = physical_problem(params)
    if problem is not None:
        raise InputError(plan.spec.path, "coefficients", f"run {i}: {problem}")
