"""A sweep's directory: the finished chunks as they come, then `results.parquet`,
`summary.json`, the figures and the worst cases as scenario files (docs/sweeps.md).

    DIR/sweep.json            what is being run (its digest decides whether --resume fits)
    DIR/chunks/*.parquet      the rows of each finished chunk, until the sweep is complete
    DIR/results.parquet       one row per run, sorted by run index
    DIR/summary.json          pass rates with Wilson intervals, clearances, related inputs
    DIR/figures/*.png         clearance histograms; a scatter per failing check
    DIR/worst/<run>.toml      each check's worst run, a scenario that `extends` the base

Every file is written through `sim.outputs.atomic`. Ctrl-C (or any failure) leaves the
finished chunks in place; `--resume` reads them and runs only the rest, and the table it ends
with is the one an uninterrupted sweep writes.
"""

from __future__ import annotations

import json
import math
import os
import shlex
import shutil
from pathlib import Path
from typing import Any

from sim.errors import InputError
from sim.lazy import lazy_import
from sim.outputs.atomic import atomic_target
from sim.outputs.sweep_plots import check_scatter, clearance_histograms
from sim.outputs.toml_text import dumps
from sim.study.sweep.plan import SweepPlan
from sim.study.sweep.stats import check_columns, columns

# pyarrow takes a while to import: only a sweep's files need it.
pa = lazy_import("pyarrow")
pq = lazy_import("pyarrow.parquet")

STATE_NAME = "sweep.json"
RESULTS_NAME = "results.parquet"
SUMMARY_NAME = "summary.json"
CHUNKS_DIR = "chunks"
FIGURES_DIR = "figures"
WORST_DIR = "worst"


def write_table(table: pa.Table, path: Path) -> Path:
    """A table as a Parquet file (zstd), atomically; the same table gives the same bytes."""
    with atomic_target(path) as tmp:
        pq.write_table(table, tmp, compression="zstd")
    return path


def _json_safe(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    return value


def write_json(data: Any, path: Path) -> Path:
    text = json.dumps(_json_safe(data), indent=2, allow_nan=False) + "\n"
    with atomic_target(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return path


class SweepDir:
    """The output directory of one sweep: what it holds, and the files it is handed
    (a `sim.study.sweep.drive.SweepStore`)."""

    def __init__(self, out: str | Path) -> None:
        self.out = Path(out)

    @property
    def state_path(self) -> Path:
        return self.out / STATE_NAME

    def state(self) -> dict[str, Any] | None:
        try:
            return json.loads(self.state_path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return None

    def _chunk_files(self) -> list[Path]:
        folder = self.out / CHUNKS_DIR
        return sorted(folder.glob("runs-*.parquet")) if folder.is_dir() else []

    def begin(self, plan: SweepPlan) -> None:
        """A fresh start: nothing of an earlier sweep in this directory may count as done."""
        kept = self._chunk_files()
        if kept and self.state() is not None:
            raise InputError(
                self.out,
                "--resume",
                f"holds {len(kept)} finished chunks of an unfinished sweep: add --resume "
                f"to finish it, or remove {self.out}",
            )
        for name in (CHUNKS_DIR, FIGURES_DIR, WORST_DIR):
            shutil.rmtree(self.out / name, ignore_errors=True)
        for name in (RESULTS_NAME, SUMMARY_NAME):
            (self.out / name).unlink(missing_ok=True)
        write_json({"schema": "auvsim.sweep-state/1", **plan.describe()}, self.state_path)

    def kept_tables(self) -> list[tuple[Path, pa.Table]]:
        """The tables already finished: results.parquet (a complete sweep resumed) and every
        chunk file."""
        files = self._chunk_files()
        if (self.out / RESULTS_NAME).is_file():
            files.insert(0, self.out / RESULTS_NAME)
        return [(f, pq.read_table(f)) for f in files]

    def keep(self, plan: SweepPlan, rows: list[dict[str, Any]]) -> None:
        """Write a finished chunk's rows."""
        first = min(r["run"] for r in rows)
        path = self.out / CHUNKS_DIR / f"runs-{first:07d}-{len(rows)}.parquet"
        path.parent.mkdir(parents=True, exist_ok=True)
        write_table(plan.table(rows), path)

    def finish(self, plan: SweepPlan, table: pa.Table, summary: dict[str, Any]) -> dict[str, Any]:
        """results.parquet, the figures, the worst cases and summary.json; the chunks go."""
        write_table(table, self.out / RESULTS_NAME)
        summary = dict(summary)
        summary["worst"] = self._write_worst(plan, summary, table)
        summary["figures"] = [str(p) for p in self._figures(plan, table, summary)]
        summary["files"] = {"results": str(self.out / RESULTS_NAME)}
        write_json(summary, self.out / SUMMARY_NAME)
        shutil.rmtree(self.out / CHUNKS_DIR, ignore_errors=True)
        return summary

    def _write_worst(
        self, plan: SweepPlan, summary: dict[str, Any], table: pa.Table
    ) -> list[dict[str, Any]]:
        """Each check's worst run as a scenario file that extends the base, with its value
        and normalised margin of each check it is the worst of."""
        checks = {c.id: c for c in check_columns(plan, columns(table))}
        runs: dict[int, list[str]] = {}
        for chk in summary["checks"]:
            if chk["worst_run"] is not None:
                runs.setdefault(chk["worst_run"], []).append(chk["id"])
        folder = self.out / WORST_DIR
        shutil.rmtree(folder, ignore_errors=True)
        out = []
        for run, ids in sorted(runs.items()):
            path = write_run_scenario(plan, run, folder, note=f"worst run of {', '.join(ids)}")
            out.append(
                {
                    "run": run,
                    "checks": ids,
                    "values": {
                        i: {
                            "value": float(checks[i].value[run]),
                            "margin": float(checks[i].margin[run]),
                        }
                        for i in ids
                    },
                    "scenario_file": str(path),
                    "command": shlex.join(
                        ["auvsim", "run", str(path), "--out", str(path.with_suffix(""))]
                    ),
                }
            )
        return out

    def _figures(self, plan: SweepPlan, table: pa.Table, summary: dict[str, Any]) -> list[Path]:
        cols = columns(table)
        folder = self.out / FIGURES_DIR
        shutil.rmtree(folder, ignore_errors=True)
        values = {g: cols[f"clearance.{g}.min_m"].astype(float) for g in plan.geoms}
        paths = [clearance_histograms(values, plan.margins(), folder / "clearance_histograms.png")]
        related = {c["id"]: c.get("related_inputs") or [] for c in summary["checks"]}
        checks = {c.id: c for c in plan.checks}
        for chk in check_columns(plan, cols):
            if chk.passed.all() or not related[chk.id]:
                continue
            top = related[chk.id][0]
            if chk.kind == "paper":
                spec = checks[chk.id]
                bounds = list(spec.range) if spec.range else []
                if spec.kind == "mean_in_window":
                    bounds = [spec.target - spec.limit, spec.target + spec.limit]
                elif not bounds:
                    bounds = [spec.limit if spec.limit is not None else spec.min_duration_s]
            else:
                bounds = [plan.margins()[chk.id.removeprefix("clearance.")]]
            paths.append(
                check_scatter(
                    cols[top["input"]].astype(float),
                    chk.value,
                    chk.passed,
                    xlabel=top["input"],
                    ylabel=f"{chk.id} (measured)",
                    title=f"{chk.statement}\nSpearman rho {top['spearman_rho']:+.2f}",
                    bounds=bounds,
                    path=folder / f"scatter_{chk.id}.png",
                )
            )
        return paths


def write_run_scenario(plan: SweepPlan, run: int, folder: Path, *, note: str = "") -> Path:
    """Run `run` of the sweep as a scenario file in `folder`: it `extends` the base with
    exactly that run's overrides, so `auvsim run FILE` reproduces the run alone."""
    folder.mkdir(parents=True, exist_ok=True)
    name = plan.run_name(run)
    path = folder / f"{name}.toml"
    base = Path(plan.base.path).resolve()
    try:
        extends = os.path.relpath(base, folder.resolve())
    except ValueError:  # another drive
        extends = str(base)
    head = [
        f"# Run {run} of sweep {plan.spec.name} ({plan.spec.path}){': ' + note if note else ''}.",
        f"# Reproduce it alone: {shlex.join(['auvsim', 'run', str(path)])}",
    ]
    body = dumps({"name": name, "extends": extends, **plan.overrides(run)})
    with atomic_target(path) as tmp:
        tmp.write_text("\n".join(head) + "\n" + body, encoding="utf-8")
    return path
