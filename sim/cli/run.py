"""`auvsim run SCENARIO [--out DIR] [--rrd FILE | --no-rrd] [--set KEY=VALUE ...] [--duration
S]`."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path

from sim.api import (
    check_run_targets,
    default_run_dir,
    load_scenario,
    run_scenario,
    with_overrides,
    write_outputs,
)
from sim.cli.base import (
    EXIT_DIVERGED,
    EXIT_OK,
    Command,
    add_variant_args,
    blaming,
    variant,
    writing,
)
from sim.outputs.printout import navigation_summary_line
from sim.outputs.recording import RRD_NAME
from sim.run.paper_checks import describe
from sim.run.warnings import completed_line, run_warnings


def _progress_printer() -> Callable[[float, float], None] | None:
    """A progress bar on stderr when it is a terminal; nothing otherwise."""
    if not sys.stderr.isatty():
        return None
    width = 30

    def show(t: float, total: float) -> None:
        frac = min(1.0, t / total) if total > 0 else 1.0
        bar = "#" * round(frac * width)
        end = "\n" if frac >= 1.0 else ""
        sys.stderr.write(f"\r[{bar:<{width}}] {t:6.1f} / {total:.1f} s{end}")
        sys.stderr.flush()

    return show


# --- run --------------------------------------------------------------------------------------
def _run_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", type=Path, help="scenario TOML file")
    p.add_argument(
        "--out",
        type=Path,
        default=None,
        help="output directory (default: out/<scenario name>); an existing one is replaced "
        "whole, and only if it holds nothing but a previous run's files",
    )
    rrd = p.add_mutually_exclusive_group()
    rrd.add_argument(
        "--rrd",
        type=Path,
        default=None,
        metavar="FILE",
        help="write the Rerun recording to FILE (.rrd) instead of DIR/recording.rrd",
    )
    rrd.add_argument(
        "--no-rrd", action="store_true", help="write no Rerun recording (faster for batch runs)"
    )
    add_variant_args(p)


def _run(args: argparse.Namespace) -> int:
    given = variant(args)
    scenario = load_scenario(args.scenario)
    # The variant is validated before anything else: bad overrides cost nothing. It names
    # the default directory (`--set name=...`).
    with blaming(given):
        varied = with_overrides(scenario, given.table) if given else scenario
    out = args.out if args.out is not None else default_run_dir(varied)
    # Where the outputs go is fixed before any user code runs (a controller's factory may
    # change the current directory): absolute paths, shown as given.
    out_dir = out.absolute()
    rrd = None if args.rrd is None else args.rrd.absolute()
    # The targets are checked before the run: bad input costs nothing and writes nothing.
    check_run_targets(out_dir, None if args.no_rrd else rrd)
    with blaming(given):  # what the run refuses before it starts, named by its option
        result = run_scenario(scenario, overrides=given.table, progress=_progress_printer())
    with writing(out_dir, "--out"):
        write_outputs(result, out_dir, recording=not args.no_rrd, rrd=rrd)
    final = result.as_dict()
    print(
        f"{varied.name}: {result.status}, {result.table.shape[0]} rows, {result.steps} steps, "
        f"{result.wall_time_s:.2f} s wall; final depth {final['z'][-1]:.3f} m, "
        f"speed {final['u'][-1]:.3f} m/s -> {out}"
    )
    if not args.no_rrd:
        print(f"  recording: {args.rrd if args.rrd is not None else out / RRD_NAME}")
    if result.designs:
        made = ", ".join(f"{p.kind} {p.source} ({p.digest[:12]})" for p in result.designs)
        print(f"  designs: {made}")
    if given:
        print(f"  overrides: {given.text}")
    for note in varied.dropped:
        print(f"  left out: {note}")
    for chk in result.paper_checks or []:
        print(f"  {describe(chk)}")
    if (nav := navigation_summary_line(result)) is not None:
        print(f"  {nav}")
    warnings = run_warnings(result)
    for w in warnings:
        print(f"  warning: {w['message']}")
    print(completed_line(result, warnings))
    if result.partial:
        print(
            f"auvsim: simulation stopped at {result.message} (partial log in {out})",
            file=sys.stderr,
        )
        return EXIT_DIVERGED
    return EXIT_OK


COMMAND = Command(
    "run",
    "run a scenario headless; write trajectory.csv, summary.json and recording.rrd",
    _run_args,
    _run,
)
