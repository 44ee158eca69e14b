"""`auvsim vehicle describe MODEL [--json FILE]`: a vehicle's data, checked and described (mass,
weight and buoyancy, centres, the eigenvalues of M, the thrust-configuration matrix and its
rank, the largest force and moment per degree of freedom) with its sanity checks (the hull's
volume against m / rho, actuator sites the force law does not use, the paper's lever-arm
note: printed as `warning: FILE: KEY: ...` lines, never an exit status of their own);
`--json` writes what a reader needs to re-derive its dynamics, the checks in `volumes` and
`warnings` (docs/vehicles.md)."""

from __future__ import annotations

import argparse
from pathlib import Path

from sim.api import describe_vehicle, write_vehicle_description
from sim.cli.base import EXIT_OK, Command, writing


def _args(p: argparse.ArgumentParser) -> None:
    p.add_argument("action", choices=["describe"], help="what to do with the vehicle")
    p.add_argument(
        "model",
        help="the vehicle: a folder of models/ by name (bluerov2_heavy, dusauv) or a path",
    )
    p.add_argument("--json", type=Path, metavar="FILE.json", help="also write it as JSON")


def _vehicle(args: argparse.Namespace) -> int:
    if args.json is not None:
        with writing(args.json, "--json"):
            write_vehicle_description(args.model, args.json)
    print(describe_vehicle(args.model).text())
    return EXIT_OK


COMMAND = Command(
    "vehicle",
    "describe a vehicle from its data: mass and buoyancy, M's eigenvalues, the thrust "
    "configuration, its rank and the force each degree of freedom can get, and warnings of "
    "a hull volume off m / rho or an actuator site the force law ignores",
    _args,
    _vehicle,
)
