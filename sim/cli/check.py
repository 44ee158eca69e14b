"""`auvsim check SCENARIO [--static] [--json FILE] [--set KEY=VALUE ...] [--duration S]`: will
the manoeuvre stay inside the basin, off the floor, below the surface? Exit 0 when every
`[checks]` margin holds, 1 when one is violated (printing which one, when and by how much), 2
on bad input, 3 if the run diverged.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from sim.api import check_scenario, load_scenario, static_check, with_overrides
from sim.cli.base import (
    EXIT_CHECK_FAILED,
    EXIT_DIVERGED,
    EXIT_OK,
    Command,
    add_variant_args,
    blaming,
    variant,
    writing,
)
from sim.outputs.atomic import atomic_target, check_target
from sim.outputs.files import with_units

_REPORT_KEYS = {"scenario", "mode", "clearances", "static"}


def is_check_report(path: Path) -> bool:
    """A JSON file holding a previous `auvsim check` report, which a new one may replace."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return False
    return isinstance(data, dict) and _REPORT_KEYS <= set(data)


def _args(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", type=Path, help="scenario TOML file")
    p.add_argument(
        "--static",
        action="store_true",
        help="check the initial pose, the commanded depths and the waypoints without running",
    )
    p.add_argument(
        "--json", type=Path, default=None, metavar="FILE", help="also write the report as JSON"
    )
    add_variant_args(p)


def _check(args: argparse.Namespace) -> int:
    given = variant(args)
    scenario = load_scenario(args.scenario)
    with blaming(given):  # before anything else: bad overrides cost nothing
        varied = with_overrides(scenario, given.table) if given else scenario
    target = {"option": "--json", "replaceable": is_check_report, "what": "check report"}
    # Fixed before any user code runs (a controller's factory may change the current
    # directory).
    report_file = None if args.json is None else args.json.absolute()
    if report_file is not None:  # before the run: bad input writes nothing and costs nothing
        check_target(report_file, **target)
    with blaming(given):
        check = static_check if args.static else check_scenario
        report = check(scenario, overrides=given.table)
    if given:
        print(f"overrides: {given.text}")
        for note in varied.dropped:
            print(f"left out: {note}")
    for line in report.lines():
        print(line)
    if report_file is not None:
        text = json.dumps(with_units(report.as_dict()), indent=2, allow_nan=False) + "\n"
        with writing(report_file, "--json"), atomic_target(report_file, **target) as tmp:
            tmp.write_text(text, encoding="utf-8")
    if report.status != "ok":
        return EXIT_DIVERGED
    return EXIT_OK if report.passed else EXIT_CHECK_FAILED


COMMAND = Command(
    "check",
    "report the hull's minimum clearance to the basin's walls, floor and surface against the "
    "scenario's [checks] margins (exit 1 if one is violated)",
    _args,
    _check,
)
