"""What `auvsim tune` writes: the best weights as a controller file ready to use, their
checks measured on a run that reads that file, and the convergence plot.

    DIR/weights.toml      an `auvsim.lq/1` weights file: [controller] weights = "DIR/weights.toml"
    DIR/tune.json         start, bounds, best weights, the measured checks, each generation
    DIR/convergence.png   the best smallest margin against simulations run
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from controllers.config import Q_KEYS
from sim.outputs.atomic import atomic_target, check_target
from sim.outputs.files import holds_only
from sim.outputs.sweep_files import json_text
from sim.outputs.sweep_plots import convergence
from sim.outputs.toml_text import dumps
from sim.run.control import load_controller_config
from sim.study.tune import TuneResult
from sim.tomlfile import read_toml

WEIGHTS_NAME = "weights.toml"
TUNE_NAME = "tune.json"
PLOT_NAME = "convergence.png"
_ENTRY = ("value", "unit", "source")


def weights_file_text(result: TuneResult) -> str:
    """The tuned weights as a weights file: the scenario's design settings, and Q and R with
    their units, each tuned value saying how it was found."""
    sc = result.scenario
    loaded = load_controller_config(sc)
    raw = read_toml(loaded.path, what="LQ weights file")
    how = (
        f"auvsim tune on {sc.path}: differential evolution over log10 of "
        f"{', '.join(result.names)} within {result.decades:g} decades, {result.evaluations} "
        f"simulations (seed {result.seed}); smallest normalised margin {result.best_margin:.4f}"
    )
    design = {
        key: {
            "value": value,
            "unit": raw["design"][key]["unit"],
            "source": raw["design"][key]["source"]
            if value == raw["design"][key]["value"]
            else f"from {sc.path}",
        }
        for key, value in loaded.config.design.model_dump().items()
    }
    weights = result.weights()
    tables: dict[str, Any] = {"schema": "auvsim.lq/1", "design": design, "Q": {}, "R": {}}
    for table, keys in (("Q", Q_KEYS), ("R", ("uT",))):
        for key in keys:
            name = f"{table}.{key}"
            source = how if name in result.names else f"not tuned: as in {sc.path}"
            tables[table][key] = {
                "value": weights[table][key],
                "unit": raw[table][key]["unit"],
                "source": source,
            }
    head = (
        f"# LQ weights tuned by `auvsim tune` for {sc.name} ({sc.path}).\n"
        f'# Use them: [controller] weights = "<path of this file>"\n'
    )
    return head + dumps(tables, inline=_ENTRY)


_NAMES = frozenset({WEIGHTS_NAME, TUNE_NAME, PLOT_NAME})


def is_tune_directory(path: Path) -> bool:
    """A folder holding nothing but a tune's files (or nothing): what a tune may replace."""
    return holds_only(_NAMES)(path)


def check_tune_target(out: str | Path) -> Path:
    """`out` if a tune may write its directory there, else `InputError` naming `--out`:
    checked before the search, so that a bad target costs no simulation."""
    return check_target(
        out, directory=True, option="--out", replaceable=is_tune_directory, what="tune directory"
    )


def write_tune(result: TuneResult, out: str | Path) -> dict[str, Any]:
    """Write the weights file, tune.json (with the checks `sim.study.tune.verify` measured
    with the best weights) and the convergence plot into `out`, all or nothing: staged beside
    it and published whole (a previous tune's directory there is replaced)."""
    out = Path(out)
    weights_path = out / WEIGHTS_NAME
    with atomic_target(
        out, directory=True, option="--out", replaceable=is_tune_directory, what="tune directory"
    ) as tmp:
        (tmp / WEIGHTS_NAME).write_text(weights_file_text(result), encoding="utf-8")
        summary = _summary(result, weights_path, out / PLOT_NAME)
        history = result.history
        convergence(
            [h["evaluations"] for h in history],
            [h["best"] for h in history],
            [h["generation_median"] for h in history],
            title=f"auvsim tune {result.scenario.name}: {', '.join(result.names)}",
            path=tmp / PLOT_NAME,
        )
        (tmp / TUNE_NAME).write_text(json_text(summary), encoding="utf-8")
    return summary


def _summary(result: TuneResult, weights_path: Path, plot: Path) -> dict[str, Any]:
    history = result.history
    return {
        "schema": "auvsim.tune/1",
        "scenario": result.scenario.path,
        "weights_file": str(weights_path),
        "searched": list(result.names),
        "start": {n: result.start[n] for n in result.names},
        "bounds": {n: list(b) for n, b in result.bounds.items()},
        "best": result.best,
        "start_margin": result.start_margin,
        "best_margin": result.best_margin,
        "passed": result.passed,
        "status": result.check_status,
        "checks": result.checks,
        "budget": result.budget,
        "population": result.population,
        "evaluations": result.evaluations,
        "seed": result.seed,
        "optimizer": result.message,
        "history": history,
        "figure": str(plot),
    }
