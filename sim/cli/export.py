"""`auvsim export-mjcf SCENARIO.toml --out FILE.xml`: the scenario's whole scene as one MJCF."""

from __future__ import annotations

import argparse
from pathlib import Path

from sim.api import export_mjcf
from sim.cli.base import EXIT_OK, Command, writing


def _args(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", type=Path, help="scenario TOML file")
    p.add_argument("--out", type=Path, required=True, metavar="FILE.xml", help="MJCF to write")


def _export(args: argparse.Namespace) -> int:
    with writing(args.out, "--out"):
        print(export_mjcf(args.scenario, args.out))
    return EXIT_OK


COMMAND = Command(
    "export-mjcf",
    "write the scenario's complete scene (basin, vehicle, native force-law configuration, "
    "initial state) as one MJCF file for plain MuJoCo",
    _args,
    _export,
)
