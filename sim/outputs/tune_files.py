"""What `auvsim tune` writes: the best weights as a controller file ready to use, their
checks measured on a run that reads that file, and the convergence plot.

    DIR/weights.toml      an `auvsim.lq/1` weights file: [controller] weights = "DIR/weights.toml"
                          (a PID's tune: DIR/gains.toml, an `auvsim.pid/1` gains file,
                          [controller] type = "pid", gains = "DIR/gains.toml"; the
                          depth-and-heading autopilot's: DIR/gains.toml, a tuning file with
                          its `[depth_heading]` table, [controller] type = "depth_heading",
                          tuning = "DIR/gains.toml"; a Python controller's: DIR/gains.toml,
                          a scenario that extends the one tuned with the best
                          [controller.params]: run it, or copy that table into yours)
    DIR/tune.json         start, bounds, best weights, the measured checks, each generation
    DIR/convergence.png   the best smallest margin against simulations run
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from controllers.config import Q_KEYS
from controllers.depth_heading import ACTUATORS
from controllers.depth_heading import SECTION as DEPTH_HEADING
from controllers.pid import PID_TABLES
from sim.errors import shown_path
from sim.outputs.atomic import atomic_target, check_target
from sim.outputs.kinds import (  # a tune directory's names (re-exported)
    GAINS_NAME,
    PLOT_NAME,
    TUNE_NAME,
    WEIGHTS_NAME,
    is_tune_directory,
)
from sim.outputs.sweep_files import json_text
from sim.outputs.sweep_plots import convergence
from sim.outputs.toml_text import dumps
from sim.run.control import load_controller_config, load_pid_config
from sim.study.tune import PARAMS, TuneResult, default_names, depth_heading_tuning
from sim.tomlfile import read_toml

_ENTRY = ("value", "unit", "source")
# What the scenario a Python controller's tune writes is named: the tuned one's name and this.
TUNED_SUFFIX = "_tuned"


def weights_file_text(result: TuneResult) -> str:
    """The tuned weights as a weights file: the scenario's design settings, Q and R with their
    units, each tuned value saying how it was found, and the weights file's other tables."""
    sc = result.scenario
    loaded = load_controller_config(sc)
    raw = read_toml(loaded.path, what="LQ weights file")
    how = (
        f"auvsim tune on {shown_path(sc.path)}: differential evolution over log10 of "
        f"{', '.join(result.names)} within {result.decades:g} decades, {result.evaluations} "
        f"simulations (seed {result.seed}); smallest normalised margin {result.best_margin:.4f}"
    )
    design = {
        key: {
            "value": value,
            "unit": raw["design"][key]["unit"],
            "source": raw["design"][key]["source"]
            if value == raw["design"][key]["value"]
            else f"from {shown_path(sc.path)}",
        }
        for key, value in loaded.config.design.model_dump().items()
    }
    weights = result.weights()
    tables: dict[str, Any] = {"schema": "auvsim.lq/1", "design": design, "Q": {}, "R": {}}
    for table, keys in (("Q", Q_KEYS), ("R", ("uT",))):
        for key in keys:
            name = f"{table}.{key}"
            source = how if name in result.names else f"not tuned: as in {shown_path(sc.path)}"
            tables[table][key] = {
                "value": weights[table][key],
                "unit": raw[table][key]["unit"],
                "source": source,
            }
    # The tables the search does not touch (the Kalman filter's, the fault designs'), as the
    # weights file has them: the file serves the LQG and the reconfigured LQ as its base did.
    for table, entries in raw.items():
        if table not in tables:
            tables[table] = entries
    head = (
        f"# LQ weights tuned by `auvsim tune` for {sc.name} ({shown_path(sc.path)}).\n"
        f'# Use them: [controller] weights = "<path of this file>"\n'
    )
    return head + dumps(tables, inline=_ENTRY)


def gains_file_text(result: TuneResult) -> str:
    """The tuned PID gains as a gains file: every table of the scenario's, with its units,
    each tuned value saying how it was found."""
    sc = result.scenario
    raw = read_toml(load_pid_config(sc).path, what="PID gains file")
    how = (
        f"auvsim tune on {shown_path(sc.path)}: differential evolution over log10 of "
        f"{', '.join(result.names)} within {result.decades:g} decades, {result.evaluations} "
        f"simulations (seed {result.seed}); smallest normalised margin {result.best_margin:.4f}"
    )
    values = result.weights()
    tables: dict[str, Any] = {"schema": "auvsim.pid/1"}
    for table in PID_TABLES:
        tables[table] = {
            key: {
                "value": value,
                "unit": raw[table][key]["unit"],
                "source": how
                if f"{table}.{key}" in result.names
                else f"not tuned: as in {shown_path(sc.path)}",
            }
            for key, value in values[table].items()
        }
    head = (
        f"# PID gains tuned by `auvsim tune` for {sc.name} ({shown_path(sc.path)}).\n"
        f'# Use them: [controller] type = "pid", gains = "<path of this file>"\n'
    )
    return head + dumps(tables, inline=_ENTRY)


def tuning_file_text(result: TuneResult) -> str:
    """The tuned depth-and-heading autopilot's gains as a tuning file: the scenario's tuning
    file with its `[depth_heading]` table's tuned values replaced, each saying how it was
    found (the command that reproduces the search, `--weights` left out when the search was
    the default one; its margin), a value the scenario's `[controller.depth_heading]` gave
    saying so, the others and the actuators' names as the file has them, and the file's
    other tables (not the autopilot's) copied."""
    sc = result.scenario
    path, _ = depth_heading_tuning(sc)
    raw = read_toml(path, what="controller tuning file")
    shown = shown_path(sc.path)
    command = _tune_command(result, shown, f"--decades {result.decades:g} ")
    how = (
        f"tuned by `{command}`: differential evolution over log10 of the gains searched, "
        f"{result.evaluations} simulations; smallest normalised margin "
        f"{result.best_margin:.4f} (from {result.start_margin:.4f})"
    )
    values = result.weights()[DEPTH_HEADING]
    given = sc.controller.depth_heading
    table: dict[str, Any] = {}
    for key, entry in raw[DEPTH_HEADING].items():
        if key == ACTUATORS:
            table[key] = dict(entry)
        elif f"{DEPTH_HEADING}.{key}" in result.names:
            table[key] = {"value": values[key], "unit": entry["unit"], "source": how}
        elif key in given:
            # What the scenario's [controller.depth_heading] gave: the file holds it, so that a
            # scenario naming the file without those overrides runs the gains the tune ran.
            table[key] = {
                "value": float(given[key]),
                "unit": entry["unit"],
                "source": f"not tuned: from {shown} [controller.{DEPTH_HEADING}] {key}",
            }
        else:
            table[key] = dict(entry)
    tables = {k: (table if k == DEPTH_HEADING else v) for k, v in raw.items()}
    head = (
        f"# The depth-and-heading autopilot's gains tuned by `auvsim tune` for {sc.name}\n"
        f"# ({shown}), from {shown_path(path)}.\n"
        f'# Use them: [controller] type = "depth_heading", tuning = "<path of this file>"\n'
        f"# (a [controller.depth_heading] gain of the scenario would override the file's).\n"
    )
    return head + dumps(tables, inline=_ENTRY)


def params_scenario_text(result: TuneResult) -> str:
    """A Python controller's tuned `[controller.params]` as a scenario that `extends` the one
    tuned (its file, by its absolute path) with the values found: `auvsim run` it as it is, or
    copy its table into a scenario of one's own. Its header says how they were found (the
    command that reproduces the search, `--weights` left out when the search was the default
    one; the margin) and each value's start and bounds. The params not searched stay as the
    scenario has them (a table of `extends` merges key by key)."""
    sc = result.scenario
    shown = shown_path(sc.path)
    command = _tune_command(result, shown)
    values = result.weights()[PARAMS]
    lines = [
        f"# [controller.params] of {sc.name} ({shown}) tuned by\n",
        f"#   {command}\n",
        f"# differential evolution over the bounds of its [tune.params], {result.evaluations} "
        f"simulations;\n",
        f"# smallest normalised margin {result.best_margin:.4f} (from "
        f"{result.start_margin:.4f}).\n",
    ]
    for name in result.names:
        low, high = result.bounds[name]
        lines.append(
            f"#   {name.split('.', 1)[1]}: {result.start[name]:.6g} -> {result.best[name]:.6g} "
            f"(searched in [{low:g}, {high:g}], {result.scales.get(name, 'log')} scale)\n"
        )
    lines.append(
        "# Run it (auvsim run <this file>), or copy its [controller.params] into your scenario.\n"
    )
    content = {
        "extends": str(Path(sc.path).resolve()),
        "name": f"{sc.name}{TUNED_SUFFIX}",
        "description": f"{sc.name} with the [controller.params] auvsim tune found",
        "controller": {PARAMS: values},
    }
    return "".join(lines) + dumps(content)


# Each controller's file: its text, and the key tune.json names it by.
_WRITERS = {
    "lq": weights_file_text,
    "pid": gains_file_text,
    "depth_heading": tuning_file_text,
    "python": params_scenario_text,
}
FILE_KEYS = {
    "lq": "weights_file",
    "pid": "gains_file",
    "depth_heading": "tuning_file",
    "python": "scenario_file",
}


def _tune_command(result: TuneResult, shown: str, decades: str = "") -> str:
    """The `auvsim tune` command that makes `result` again (`decades`: its `--decades D `, for
    a search in decades about the scenario's gains)."""
    command = (
        f"auvsim tune {shown} --budget {result.budget} --population {result.population} "
        f"{decades}--seed {result.seed}"
    )
    if result.names != default_names(result):
        command += f" --weights {','.join(result.names)}"
    return command


def check_tune_target(out: str | Path) -> Path:
    """`out` if a tune may write its directory there, else `InputError` naming `--out`:
    checked before the search, so that a bad target costs no simulation."""
    return check_target(
        out, directory=True, option="--out", replaceable=is_tune_directory, what="tune directory"
    )


def write_tune(result: TuneResult, out: str | Path) -> dict[str, Any]:
    """Write the weights file (a PID's: the gains file; the depth-and-heading autopilot's: its
    tuning file, also named gains.toml), tune.json (with the checks `sim.study.tune.verify`
    measured with the best weights) and the convergence plot into `out`, all or nothing:
    staged beside it and published whole (a previous tune's directory there is replaced)."""
    out = Path(out)
    name = WEIGHTS_NAME if result.controller == "lq" else GAINS_NAME
    weights_path = out / name
    with atomic_target(
        out, directory=True, option="--out", replaceable=is_tune_directory, what="tune directory"
    ) as tmp:
        text = _WRITERS[result.controller](result)
        (tmp / name).write_text(text, encoding="utf-8")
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
        FILE_KEYS[result.controller]: str(weights_path),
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
        # A Python controller's bounds are its own, each on its scale ("log" or "linear").
        **({"scales": result.scales} if result.controller == "python" else {}),
    }
