"""A sweep's directory (docs/sweeps.md): the store the study hands its rows to
(`sim.study.sweep.drive.SweepStore`). It writes and reads back; the study decides.

    DIR/sweep.json            which sweep the results are (its identity, `spec_hash`)
    DIR/results.parquet       one row per run, sorted by run index
    DIR/summary.json          pass rates with Wilson intervals, clearances, related inputs
    DIR/figures/*.png         clearance histograms; a scatter per failing check
    DIR/worst/<run>.toml      each check's worst run, a scenario that `extends` the base
    DIR/.work/                a sweep under way: its sweep.json and the finished chunks
                              (chunks/runs-*.parquet), until it is published

The rules are run's (sim/outputs/atomic.py): `--out` is checked before any work (the current
directory, its parents, home, mount points, a file, a symbolic link, a folder with anything
but a sweep's files are bad input); a sweep under way holds a lock on the directory, so a
second sweep on it is refused at once; the finished sweep is staged beside the directory and
published whole, so a previous sweep there is replaced only once the new one is complete, and
a failure (a full disk included) publishes nothing. Ctrl-C, a worker that dies and a failure
after the runs (the statistics, the figures) keep the finished chunks in `.work/`; `--resume`
reads them back, each checked to be this sweep's.
"""

from __future__ import annotations

import fcntl
import json
import math
import os
import shlex
import shutil
from pathlib import Path
from typing import Any

from sim.errors import InputError, one_line
from sim.lazy import lazy_import
from sim.outputs.atomic import atomic_target, check_target
from sim.outputs.kinds import (  # a sweep directory's names (re-exported)
    CHUNK_PREFIX,
    CHUNKS_DIR,
    FIGURES_DIR,
    RESULTS_NAME,
    STATE_NAME,
    SWEEP_SUMMARY_NAME,
    WORK_DIR,
    WORST_DIR,
    is_sweep_directory,
)
from sim.outputs.sweep_plots import (
    categorical_inputs,
    check_scatter,
    clearance_histograms,
    colouring_input,
    scatter_driver,
)
from sim.outputs.toml_text import dumps
from sim.run.scenario import deep_merge
from sim.study.sweep.drive import IDENTITY_KEY
from sim.study.sweep.plan import SweepPlan
from sim.study.sweep.stats import check_columns, columns

# pyarrow takes a while to import: only a sweep's files need it.
pa = lazy_import("pyarrow")
pq = lazy_import("pyarrow.parquet")

# The folder beside the sweep's where its worst runs' commands write (DIR_worst/).
WORST_RUNS_SUFFIX = "_worst"
_STATE_SCHEMA = "auvsim.sweep-state/1"
_OPTION = "--out"
_WHAT = "sweep directory"
SUMMARY_NAME = SWEEP_SUMMARY_NAME


def _json_safe(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    return value


def json_text(data: Any) -> str:
    return json.dumps(_json_safe(data), indent=2, allow_nan=False) + "\n"


def write_json(data: Any, path: Path) -> Path:
    """`data` as a JSON file, atomically (NaN and infinities as null)."""
    with atomic_target(path) as tmp:
        tmp.write_text(json_text(data), encoding="utf-8")
    return path


def with_identity(table: pa.Table, spec_hash: str) -> pa.Table:
    """The table carrying the sweep's identity in its schema's metadata."""
    meta = dict(table.schema.metadata or {})
    meta[IDENTITY_KEY] = spec_hash.encode()
    return table.replace_schema_metadata(meta)


def write_table(table: pa.Table, path: Path) -> Path:
    """A table as a Parquet file (zstd), atomically; the same table gives the same bytes."""
    with atomic_target(path) as tmp:
        pq.write_table(table, tmp, compression="zstd")
    return path


def read_table(path: Path) -> pa.Table:
    """A Parquet file of the sweep's; one that does not read is bad input naming it."""
    try:
        return pq.read_table(path)
    except Exception as exc:  # pyarrow raises ArrowInvalid, OSError, ... with its reason
        raise InputError(
            path, "--resume", f"is not a readable results table: {one_line(exc)}"
        ) from None


class SweepDir:
    """The output directory of one sweep (a `SweepStore`): `open` checks and locks it,
    `keep` writes each finished chunk into `.work/`, `finish` publishes the sweep whole,
    `close` lets it go."""

    def __init__(self, out: str | Path) -> None:
        # `given` names the directory in what the sweep writes (summary.json's paths, the
        # worst runs' commands), as the user typed it; every file operation uses `out`, made
        # absolute now, before any user code runs: a controller's os.chdir (with one worker
        # the runs are in this process) does not move the sweep away from what was checked.
        self.given = Path(out)
        self.out = Path(os.path.abspath(out))
        self.work = self.out / WORK_DIR
        self._lock: int | None = None
        self._made: list[Path] = []
        self._made_work = False

    # --- before any work -------------------------------------------------------------------
    def check(self) -> None:
        """The target, as every command checks its own: bad input before any work."""
        check_target(
            self.out, directory=True, option=_OPTION, replaceable=is_sweep_directory, what=_WHAT
        )

    def open(self, plan: SweepPlan, *, resume: bool) -> None:
        """Check the directory, make it if it is missing, and lock it for this sweep; a fresh
        sweep refuses the unfinished work of another in it and writes its own state."""
        self.check()
        self._made = [p for p in (self.out, *self.out.parents) if not p.exists()]
        try:
            self.out.mkdir(parents=True, exist_ok=True)
            fd = os.open(self.out, os.O_RDONLY)
        except OSError as exc:
            raise InputError(
                self.out, _OPTION, f"cannot be written: {exc.strerror or exc}"
            ) from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            self._made = []
            raise InputError(
                self.out,
                _OPTION,
                "is in use by another sweep (it holds the lock): wait, or give another --out",
            ) from None
        self._lock = fd
        try:
            self._start(plan, resume)
        except BaseException:
            self.close()  # the lock and what this sweep made go with a refusal
            raise

    def _start(self, plan: SweepPlan, resume: bool) -> None:
        if resume:
            return
        kept = self._chunk_files()
        if kept:
            raise InputError(
                self.out,
                "--resume",
                f"holds {len(kept)} finished chunks of an unfinished sweep: add --resume to "
                f"finish it, or remove {self.work}",
            )
        self._made_work = not self.work.exists()
        self.work.mkdir(exist_ok=True)
        write_json({"schema": _STATE_SCHEMA, **plan.describe()}, self.work / STATE_NAME)

    def _drop_empty_work(self) -> None:
        """`.work/` goes again if this sweep made it and kept no chunk in it: a sweep that
        failed before its first chunk (a full disk) leaves the directory as it found it."""
        if self._made_work and not self._chunk_files():
            shutil.rmtree(self.work, ignore_errors=True)
        self._made_work = False

    def close(self) -> None:
        """Release the lock; a directory this sweep made and left empty goes again."""
        self._drop_empty_work()
        if self._lock is not None:
            os.close(self._lock)
            self._lock = None
        for folder in self._made:  # deepest first
            try:
                folder.rmdir()
            except OSError:
                break
        self._made = []

    # --- what is kept ----------------------------------------------------------------------
    def _read_state(self, path: Path) -> dict[str, Any] | None:
        if not path.is_file():
            return None
        try:
            state = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise InputError(path, "--resume", f"is not a sweep's state: {one_line(exc)}") from None
        if not isinstance(state, dict) or not isinstance(state.get("spec_hash"), str):
            raise InputError(path, "--resume", "is not a sweep's state (no spec_hash)")
        return state

    def state(self) -> dict[str, Any] | None:
        """The sweep this directory holds: the one under way (`.work/`), else the published
        one, else None."""
        return self._read_state(self.work / STATE_NAME) or self._read_state(self.out / STATE_NAME)

    def state_path(self) -> Path:
        under_way = self.work / STATE_NAME
        return under_way if under_way.is_file() else self.out / STATE_NAME

    def _chunk_files(self) -> list[Path]:
        folder = self.work / CHUNKS_DIR
        return sorted(folder.glob(f"{CHUNK_PREFIX}*.parquet")) if folder.is_dir() else []

    def kept_tables(self) -> list[tuple[Path, pa.Table]]:
        """The rows kept so far: the chunks of the sweep under way, or the published results
        (a finished sweep resumed)."""
        files = self._chunk_files()
        if (
            not files
            and not (self.work / STATE_NAME).is_file()
            and (self.out / RESULTS_NAME).is_file()
        ):
            files = [self.out / RESULTS_NAME]
        return [(f, read_table(f)) for f in files]

    def keep(self, plan: SweepPlan, rows: list[dict[str, Any]]) -> None:
        """Write a finished chunk's rows into `.work/chunks/`."""
        first = min(r["run"] for r in rows)
        path = self.work / CHUNKS_DIR / f"{CHUNK_PREFIX}{first:07d}-{len(rows)}.parquet"
        path.parent.mkdir(parents=True, exist_ok=True)
        write_table(with_identity(plan.table(rows), plan.spec_hash()), path)

    # --- the end ---------------------------------------------------------------------------
    def finish(self, plan: SweepPlan, table: pa.Table, summary: dict[str, Any]) -> dict[str, Any]:
        """Stage results.parquet, the figures, the worst cases, summary.json and sweep.json
        beside the directory, then publish them whole in its place (`.work/` goes with the old
        content). Returns the summary as written."""
        summary = dict(summary)
        with atomic_target(
            self.out, directory=True, option=_OPTION, replaceable=is_sweep_directory, what=_WHAT
        ) as tmp:
            pq.write_table(
                with_identity(table, plan.spec_hash()), tmp / RESULTS_NAME, compression="zstd"
            )
            summary["worst"] = self._write_worst(plan, summary, table, tmp)
            summary["figures"] = [str(p) for p in self._figures(plan, table, summary, tmp)]
            summary["files"] = {"results": str(self.given / RESULTS_NAME)}
            (tmp / SUMMARY_NAME).write_text(json_text(summary), encoding="utf-8")
            state = {"schema": _STATE_SCHEMA, **plan.describe()}
            (tmp / STATE_NAME).write_text(json_text(state), encoding="utf-8")
        return summary

    def _write_worst(
        self, plan: SweepPlan, summary: dict[str, Any], table: pa.Table, root: Path
    ) -> list[dict[str, Any]]:
        """Each check's worst run as a scenario file that extends the base, with its value
        and normalised margin of each check it is the worst of."""
        checks = {c.id: c for c in check_columns(plan, columns(table))}
        runs: dict[int, list[str]] = {}
        for chk in summary["checks"]:
            if chk["worst_run"] is not None:
                runs.setdefault(chk["worst_run"], []).append(chk["id"])
        out = []
        for run, ids in sorted(runs.items()):
            path = self.out / WORST_DIR / f"{plan.run_name(run)}.toml"
            shown = self.given / WORST_DIR / path.name
            text = run_scenario_text(plan, run, path, note=f"worst run of {', '.join(ids)}")
            staged = root / WORST_DIR / path.name
            staged.parent.mkdir(exist_ok=True)
            staged.write_text(text, encoding="utf-8")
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
                    "scenario_file": str(shown),
                    # Its run beside the sweep, not inside it: the sweep's directory holds
                    # only the sweep's files, so that it stays replaceable and resumable.
                    "command": shlex.join(
                        ["auvsim", "run", str(shown), "--out", str(self._worst_run_dir(plan, run))]
                    ),
                }
            )
        return out

    def _worst_run_dir(self, plan: SweepPlan, run: int) -> Path:
        """Where the printed command writes a worst run: DIR_worst/<name>_<run>/."""
        return self.given.parent / f"{self.given.name}{WORST_RUNS_SUFFIX}" / plan.run_name(run)

    def _figures(
        self, plan: SweepPlan, table: pa.Table, summary: dict[str, Any], root: Path
    ) -> list[Path]:
        """The figures, drawn into `root/figures`; their final paths."""
        cols = columns(table)
        folder = root / FIGURES_DIR
        values = {g: cols[f"clearance.{g}.min_m"].astype(float) for g in plan.geoms}
        drawn = [clearance_histograms(values, plan.margins(), folder / "clearance_histograms.png")]
        related = {c["id"]: c.get("related_inputs") or [] for c in summary["checks"]}
        checks = {c.id: c for c in plan.checks}
        categories = categorical_inputs(cols)
        for chk in check_columns(plan, cols):
            top = scatter_driver(related[chk.id])
            if chk.passed.all() or top is None:
                continue
            if chk.kind == "paper":
                spec = checks[chk.id]
                bounds = list(spec.range) if spec.range else []
                if spec.kind == "mean_in_window":
                    bounds = [spec.target - spec.limit, spec.target + spec.limit]
                elif not bounds:
                    bounds = [spec.limit if spec.limit is not None else spec.min_duration_s]
            else:
                bounds = [plan.margins()[chk.id.removeprefix("clearance.")]]
            drawn.append(
                check_scatter(
                    cols[top["input"]].astype(float),
                    chk.value,
                    chk.passed,
                    xlabel=top["input"],
                    ylabel=f"{chk.id} (measured)",
                    title=f"{chk.statement}\nSpearman rho {top['spearman_rho']:+.2f}",
                    bounds=bounds,
                    path=folder / f"scatter_{chk.id}.png",
                    check=checks.get(chk.id),
                    colour_by=colouring_input(categories, chk.passed),
                )
            )
        return [self.given / FIGURES_DIR / p.name for p in drawn]


def run_scenario_text(plan: SweepPlan, run: int, path: Path, *, note: str = "") -> str:
    """Run `run` of the sweep as the text of a scenario file at `path`: it `extends` the base
    with exactly that run's overrides (and the base's, `auvsim sweep --set`), so `auvsim run
    FILE` reproduces the run alone."""
    name = plan.run_name(run)
    base = Path(plan.base.path).resolve()
    try:
        extends = os.path.relpath(base, path.parent.resolve())
    except ValueError:  # another drive
        extends = str(base)
    head = [
        f"# Run {run} of sweep {plan.spec.name} ({plan.spec.path}){': ' + note if note else ''}.",
        f"# Reproduce it alone: {shlex.join(['auvsim', 'run', str(path)])}",
    ]
    # What `--set` gave the base comes first: the run's own overrides apply over it.
    over = deep_merge(plan.base_overrides, plan.overrides(run))
    body = dumps({"name": name, "extends": extends, **over})
    return "\n".join(head) + "\n" + body


def write_run_scenario(plan: SweepPlan, run: int, folder: Path, *, note: str = "") -> Path:
    """Run `run` of the sweep as a scenario file in `folder` (`run_scenario_text`)."""
    path = folder / f"{plan.run_name(run)}.toml"
    folder.mkdir(parents=True, exist_ok=True)
    with atomic_target(path) as tmp:
        tmp.write_text(run_scenario_text(plan, run, path, note=note), encoding="utf-8")
    return path
