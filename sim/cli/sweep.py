"""`auvsim sweep SWEEP.toml [--out DIR] [--workers N | --dask ADDRESS] [--resume] [--set KEY=VALUE
...] [--duration S]`: many runs of one base scenario (docs/sweeps.md), the overrides applied to the
base (summary.json's `sweep.overrides`). Writes DIR/results.parquet (one row per run),
DIR/summary.json, DIR/figures and DIR/worst; prints the runs by status and each check's pass rate.
Exit 0 when the sweep ran (failing checks and failed runs are results, not errors), 2 on bad input
(a write that fails, a full disk included, is bad input naming --out: nothing is published), 3 when
it stopped short (a worker process died, or the statistics or figures failed: nothing is published,
the finished runs are kept), 130 on Ctrl-C and 143 on SIGTERM (the finished runs are kept: --resume
finishes the rest).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from sim.api import load_scenario, sweep, with_overrides
from sim.cli.base import (
    EXIT_DIVERGED,
    EXIT_INTERRUPTED,
    EXIT_OK,
    EXIT_TERMINATED,
    Command,
    Terminated,
    Variant,
    add_variant_args,
    blaming,
    variant,
    writing,
)
from sim.errors import InputError
from sim.lazy import lazy_import
from sim.outputs.files import default_out_dir
from sim.outputs.kinds import SWEEP_SUMMARY_NAME

if TYPE_CHECKING:
    from sim.study.executors import DaskTLS

# The sweep machinery loads when this command runs, not when the command line starts.
_executors = lazy_import("sim.study.executors")
_drive = lazy_import("sim.study.sweep.drive")
_spec = lazy_import("sim.study.sweep.spec")
# A sweep that stopped short keeps its finished runs, as a diverged run keeps its partial log.
EXIT_STOPPED_SHORT = EXIT_DIVERGED
# Sweeps of fewer runs are checked in a few seconds: no line for that.
CHECKING_SHOWN_FROM = 10_000


def _args(p: argparse.ArgumentParser) -> None:
    p.add_argument("sweep", type=Path, help="sweep TOML file (schema auvsim.sweep/1)")
    p.add_argument("--out", type=Path, default=None, help="output directory (default out/<name>)")
    where = p.add_mutually_exclusive_group()
    where.add_argument(
        "--workers", type=int, default=None, help="local worker processes (default: every core)"
    )
    where.add_argument(
        "--dask", default=None, metavar="ADDRESS", help="run on this Dask scheduler instead"
    )
    p.add_argument(
        "--dask-timeout",
        type=float,
        default=10.0,
        metavar="S",
        help="seconds to wait for the scheduler to answer (default 10)",
    )
    for name, what in (
        ("ca", "the certificate authority that signed the cluster's certificates"),
        ("cert", "this client's certificate"),
        ("key", "this client's private key (if not in the certificate file)"),
    ):
        p.add_argument(
            f"--dask-tls-{name}",
            type=Path,
            default=None,
            metavar="FILE.pem",
            help=f"for a tls:// scheduler: {what}",
        )
    p.add_argument(
        "--chunk-size", type=int, default=None, metavar="N", help="runs per batch (default: auto)"
    )
    p.add_argument("--resume", action="store_true", help="finish an interrupted sweep in --out DIR")
    add_variant_args(p, "the base scenario")


def _duration(s: float | None) -> str:
    if s is None:
        return "--:--"
    s = round(s)
    return (
        f"{s // 3600}:{s % 3600 // 60:02d}:{s % 60:02d}" if s >= 3600 else f"{s // 60}:{s % 60:02d}"
    )


def progress_printer() -> Callable[[int, int], None] | None:
    """Runs done, runs per second and the ETA on stderr when it is a terminal; else nothing."""
    if not sys.stderr.isatty():
        return None
    t0 = time.monotonic()
    first: list[int] = []

    def show(done: int, total: int) -> None:
        if not first:
            first.append(done)  # runs kept from before (--resume) do not count for the rate
        new, elapsed = done - first[0], time.monotonic() - t0
        rate = new / elapsed if new and elapsed > 0 else 0.0
        eta = (total - done) / rate if rate > 0 else None
        end = "\n" if done >= total else ""
        sys.stderr.write(f"\r{done}/{total} runs  {rate:6.2f} runs/s  ETA {_duration(eta)}   {end}")
        sys.stderr.flush()

    return show


def checking_printer() -> Callable[[int, int], None] | None:
    """The runs checked before the first one starts (every run is checked to be a valid
    scenario), on stderr when it is a terminal and the sweep is large; else nothing."""
    if not sys.stderr.isatty():
        return None

    def show(done: int, total: int) -> None:
        if total < CHECKING_SHOWN_FROM:
            return
        end = "\n" if done >= total else ""
        sys.stderr.write(f"\rchecking the runs: {done}/{total}   {end}")
        sys.stderr.flush()

    return show


def status_counts(runs: dict[str, int]) -> str:
    """The runs by status as printed: each status that occurs, in summary.json's order, so
    that the parts sum to the total ("6 runs (3 ok, 3 failed)")."""
    parts = ", ".join(f"{n} {status}" for status, n in runs.items() if status != "total" and n)
    return f"{runs['total']} runs ({parts})"


def _report(summary: dict) -> None:
    print(f"{summary['sweep']['name']}: {status_counts(summary['runs'])}")
    for c in summary["checks"]:
        lo, hi = c["wilson95"]
        line = (
            f"  {c['id']:<34} {c['passed']:>6}/{c['runs']:<6} {100 * c['pass_rate']:6.1f}%  "
            f"95% [{100 * lo:5.1f}, {100 * hi:5.1f}]%"
        )
        related = c.get("related_inputs") or []
        if related:
            line += f"  most related: {related[0]['input']} (rho {related[0]['spearman_rho']:+.2f})"
        print(line)
    for name, groups in summary.get("by_input", {}).items():
        for value, g in groups.items():
            b = g["margin_broken"]
            lo, hi = b["wilson95"]
            print(
                f"  {name} = {value}: a basin margin broken in {b['count']}/{b['runs']} "
                f"{100 * b['rate']:6.1f}%  95% [{100 * lo:5.1f}, {100 * hi:5.1f}]%"
            )
    for w in summary.get("worst", []):
        print(f"  worst of {', '.join(w['checks'])}: run {w['run']}: {w['command']}")


def _tls(args: argparse.Namespace) -> DaskTLS | None:
    files = (args.dask_tls_ca, args.dask_tls_cert, args.dask_tls_key)
    if all(f is None for f in files):
        return None
    if args.dask_tls_ca is None or args.dask_tls_cert is None:
        raise InputError(None, "--dask-tls-ca", "TLS needs --dask-tls-ca and --dask-tls-cert")
    return _executors.DaskTLS(args.dask_tls_ca, args.dask_tls_cert, args.dask_tls_key)


def _again(args: argparse.Namespace, out: Path, given: Variant) -> str:
    """The command line that finishes the sweep: the same overrides, or it is another sweep."""
    again = f"auvsim sweep {args.sweep} --out {out} --resume"
    return f"{again} {given.text}" if given else again


def _sweep(args: argparse.Namespace) -> int:
    given = variant(args)
    spec = _spec.load_sweep(args.sweep)
    if given:  # the base with the overrides, before anything else: bad ones cost nothing
        with blaming(given):
            with_overrides(load_scenario(spec.resolve(spec.base)), given.table)
    out = args.out if args.out is not None else default_out_dir(spec.name, spec.path)
    # Where it is now: the runs' user code may change the current directory.
    written = Path(os.path.abspath(out))
    try:
        with writing(out, "--out"):
            sweep(
                args.sweep,
                out=out,
                workers=args.workers,
                dask=args.dask,
                dask_timeout_s=args.dask_timeout,
                dask_tls=_tls(args),
                chunk_size=args.chunk_size,
                resume=args.resume,
                progress=progress_printer(),
                checking=checking_printer(),
                overrides=given.table,
            )
    except _drive.SweepInterrupted as exc:
        what = "terminated" if isinstance(exc.signal, Terminated) else "interrupted"
        print(
            f"\nauvsim: {what}: {exc.done} of {exc.total} runs kept in {exc.out}; finish "
            f"them with: {_again(args, exc.out, given)}",
            file=sys.stderr,
        )
        return EXIT_TERMINATED if isinstance(exc.signal, Terminated) else EXIT_INTERRUPTED
    except _drive.SweepUnfinished as exc:
        print(
            f"auvsim: error: {exc}; finish them with: {_again(args, exc.out, given)}",
            file=sys.stderr,
        )
        return EXIT_STOPPED_SHORT
    summary = json.loads((written / SWEEP_SUMMARY_NAME).read_text(encoding="utf-8"))
    _report(summary)
    if given:
        print(f"  overrides of the base: {given.text}")
    print(f"  -> {out}")
    return EXIT_OK


COMMAND = Command(
    "sweep",
    "run a sweep (coefficients, start, y_G, Q and R, surface switches) of a base scenario; "
    "write results.parquet, summary.json, figures and the worst cases",
    _args,
    _sweep,
)
