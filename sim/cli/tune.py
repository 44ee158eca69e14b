"""`auvsim tune SCENARIO.toml [--budget N]`: search Q and R (log space, differential
evolution) for the largest smallest margin over the scenario's `[[paper_checks]]` (or
`[[statements]]`), or the PID's gains when the scenario's controller is the PID (`type =
"pid"`), or the depth-and-heading autopilot's (`type = "depth_heading"`), or a user's Python
controller's `[controller.params]` (`type = "python"`) within the bounds of the scenario's
`[tune.params]`. Writes DIR/weights.toml (the PID's: DIR/gains.toml; the autopilot's:
DIR/gains.toml, a tuning file; a Python controller's: DIR/gains.toml, a scenario extending the
one tuned with the params found; ready to use), DIR/tune.json (the checks measured with it)
and DIR/convergence.png. Exit 0 when the weights found pass every check, 1 when they do not, 2
on bad input.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path
from typing import Any

from sim.api import load_scenario, tune
from sim.cli.base import EXIT_CHECK_FAILED, EXIT_OK, Command, writing
from sim.errors import InputError
from sim.outputs.files import default_out_dir

# Each weight's search range without --decades, in decades of its start.
DEFAULT_DECADES = 2.0


def _args(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", type=Path, help="scenario TOML file with [[paper_checks]]")
    p.add_argument("--budget", type=int, default=200, help="simulations in all (default 200)")
    p.add_argument(
        "--weights",
        default=None,
        metavar="Q.u,...,R.uT",
        help="the weights to search, comma-separated (default: every nonzero Q weight and R); "
        "for the PID its gains, heading.kp,...,depth.pitch_limit (default: every nonzero gain); "
        "for the depth-and-heading autopilot depth_heading.<key> (default: its nonzero Kp_z, "
        "Kp_theta, Kd_theta, Ki_theta, K_w, lam, K_d and K_sigma); for a Python controller "
        "params.<key> (default: every key of the scenario's [tune.params])",
    )
    p.add_argument(
        "--decades",
        type=float,
        default=None,
        help="search each weight within this many decades of its start (default 2; a Python "
        "controller's bounds are its scenario's [tune.params])",
    )
    p.add_argument(
        "--population", type=int, default=None, help="runs per generation (default 2 x weights)"
    )
    p.add_argument("--seed", type=int, default=0, help="the optimiser's seed (default 0)")
    p.add_argument(
        "--workers", type=int, default=None, help="local worker processes (default: every core)"
    )
    p.add_argument(
        "--target-margin",
        type=float,
        default=None,
        metavar="M",
        help="stop once the smallest normalised margin reaches M (default: use the budget)",
    )
    p.add_argument(
        "--out", type=Path, default=None, help="output directory (default out/<name>_tune)"
    )


def _progress(header: str) -> Callable[[dict[str, Any]], None]:
    """Each generation's line, the header before the first: printed once the search runs,
    so that bad input (checked before it) prints nothing but its one-line error."""
    shown = False

    def generation(entry: dict[str, Any]) -> None:
        nonlocal shown
        if not shown:
            print(header)
            shown = True
        print(
            f"  generation {entry['generation']:>3}: {entry['evaluations']:>5} simulations, "
            f"best smallest margin {entry['best']:+.4f} "
            f"(this generation {entry['generation_best']:+.4f})",
            flush=True,
        )

    return generation


def _tune(args: argparse.Namespace) -> int:
    scenario = load_scenario(args.scenario)
    out = args.out
    if out is None:
        out = default_out_dir(f"{scenario.name}_tune", scenario.path)
    weights = None if args.weights is None else [w.strip() for w in args.weights.split(",")]
    kind = None if scenario.controller is None else scenario.controller.type
    if kind == "python" and args.decades is not None:
        raise InputError(
            None,
            "--decades",
            "a Python controller is searched within its scenario's [tune.params] bounds",
        )
    decades = DEFAULT_DECADES if args.decades is None else args.decades
    gains = kind in ("pid", "depth_heading", "python")
    everything = {
        "pid": "the PID gains",
        "depth_heading": "the autopilot's gains",
        "python": "the [controller.params] of [tune.params]",
    }.get(kind, "Q and R")
    header = f"{scenario.name}: tuning {', '.join(weights) if weights else everything}"
    with writing(out, "--out"):
        result = tune(
            scenario,
            budget=args.budget,
            weights=weights,
            decades=decades,
            population=args.population,
            seed=args.seed,
            workers=args.workers,
            target_margin=args.target_margin,
            out=out,
            progress=_progress(header),
        )
    summary = result.summary or {}
    for name in result.names:
        print(f"  {name}: {result.start[name]:.6g} -> {result.best[name]:.6g}")
    print(
        f"  smallest normalised margin (dimensionless: the distance inside a statement's "
        f"bound over the bound, 0 at the bound): {result.start_margin:+.4f} with the "
        f"scenario's {'gains' if gains else 'weights'} -> "
        f"{result.best_margin:+.4f} with the best"
    )
    for c in summary.get("checks", []):
        verdict = "pass" if c["pass"] else "FAIL"
        unit = c.get("unit", "")
        measured = "none" if c["measured"] is None else f"{c['measured']:.4g} {unit}".strip()
        print(
            f"  [{verdict}] {c['statement']}: measured {measured}, normalised margin "
            f"{c['margin']:+.3f}"
        )
    # tune.json names the file by its kind (sim/outputs/tune_files.py::FILE_KEYS)
    files = ("weights_file", "gains_file", "tuning_file", "scenario_file")
    written = next((summary[k] for k in files if k in summary), None)
    print(f"  -> {written}, {out / 'tune.json'}, {summary.get('figure')}")
    return EXIT_OK if summary.get("passed") else EXIT_CHECK_FAILED


COMMAND = Command(
    "tune",
    "tune the LQ weights Q and R (or the PID's or the depth-and-heading autopilot's gains, or "
    "a Python controller's [controller.params]) by simulation for the largest margin over "
    "[[paper_checks]]",
    _args,
    _tune,
)
