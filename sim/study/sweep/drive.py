"""A sweep from start to end: what is already done, the runs still to do, the table and its
statistics. The study drives the execution and the resume; a `SweepStore` (a sweep's directory,
sim/outputs/sweep_files.py) only keeps what it is handed and reads back what it kept.

Resume: the store's state says which sweep it holds (the plan's digest, `SweepPlan.spec_hash`);
a resume with another sweep is refused, and the rows kept are the runs not run again. The table
a resumed sweep ends with is the one an uninterrupted sweep writes.

A sweep with a store that cannot finish keeps what it finished: Ctrl-C is `SweepInterrupted`;
a worker that dies (`sim.study.executors.ChunkLost`) and a failure after the runs (the
statistics, the figures: nothing is published then) are `SweepUnfinished`, each with the runs
kept for `--resume`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from sim.errors import InputError, one_line
from sim.lazy import lazy_import
from sim.study.executors import ChunkLost, Executor, check_chunk_size, execute
from sim.study.sweep.plan import SweepPlan
from sim.study.sweep.stats import summarize

IDENTITY_KEY = b"auvsim.sweep.spec_hash"


def identity_of(table: pa.Table) -> str | None:
    """The sweep identity a results table carries in its schema's metadata."""
    value = (table.schema.metadata or {}).get(IDENTITY_KEY)
    return None if value is None else value.decode(errors="replace")


pa = lazy_import("pyarrow")


class SweepInterrupted(KeyboardInterrupt):
    """Ctrl-C (or SIGTERM) during a sweep: `done` of `total` runs are kept in `out`;
    `signal` is the interruption that stopped it."""

    def __init__(
        self, out: Path, done: int, total: int, *, signal: BaseException | None = None
    ) -> None:
        super().__init__(f"{done} of {total} runs kept in {out}")
        self.out, self.done, self.total, self.signal = out, done, total, signal


class SweepUnfinished(RuntimeError):
    """A sweep that stopped before it was published: `why` (one line), and `done` of `total`
    runs kept in `out` for `--resume`."""

    def __init__(self, out: Path, done: int, total: int, why: str) -> None:
        super().__init__(f"{why}; {done} of {total} runs kept in {out}")
        self.out, self.done, self.total, self.why = out, done, total, why


class SweepStore(Protocol):
    """Where a sweep keeps its finished chunks and, at the end, its results."""

    out: Path

    def open(self, plan: SweepPlan, *, resume: bool) -> None:
        """Check and hold the place for this sweep (before any work); a fresh sweep starts
        its state there."""
        ...

    def state(self) -> dict[str, Any] | None:
        """The sweep this store holds (its `describe()`), None if none."""
        ...

    def state_path(self) -> Path:
        """The file `state()` was read from (named in errors)."""
        ...

    def kept_tables(self) -> Sequence[tuple[Path, pa.Table]]:
        """Every table of rows kept so far (finished chunks, or a complete results table)."""
        ...

    def keep(self, plan: SweepPlan, rows: list[dict[str, Any]]) -> None:
        """Keep a finished chunk's rows."""
        ...

    def finish(self, plan: SweepPlan, table: pa.Table, summary: dict[str, Any]) -> dict[str, Any]:
        """Publish the results, the figures and the worst cases; the summary as written."""
        ...

    def close(self) -> None:
        """Let the place go (whatever happened)."""
        ...


def kept_rows(plan: SweepPlan, store: SweepStore) -> list[dict[str, Any]]:
    """The rows the store already holds for `plan`, each run once. A store that holds another
    sweep, a table of another sweep or of other columns, or rows of runs the plan does not
    have, is bad input naming the file and `--resume`."""
    state = store.state()
    if state is None:
        raise InputError(store.out, "--resume", "holds no sweep to resume")
    if state.get("spec_hash") != plan.spec_hash():
        raise InputError(
            store.state_path(),
            "--resume",
            "holds another sweep (the sweep file, its base, its axes or its controller's code "
            "changed): resume with the same sweep, or give another --out",
        )
    rows: dict[int, dict[str, Any]] = {}
    schema = plan.schema()
    for path, table in store.kept_tables():
        if identity_of(table) != plan.spec_hash():
            raise InputError(path, "--resume", "holds rows of another sweep (its identity differs)")
        if not table.schema.equals(schema):
            raise InputError(path, "--resume", "its columns are not this sweep's")
        for row in table.to_pylist():
            run = row["run"]
            if not isinstance(run, int) or not 0 <= run < plan.n:
                raise InputError(path, "--resume", f"holds run {run!r}, not one of this sweep's")
            rows.setdefault(run, row)
    return list(rows.values())


def run_sweep(
    plan: SweepPlan,
    executor: Executor,
    *,
    store: SweepStore | None = None,
    resume: bool = False,
    chunk_size: int | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> tuple[pa.Table, dict[str, Any]]:
    """Run a sweep (keeping each finished chunk in `store`, and resuming what it holds with
    `resume`); its table, one row per run sorted by run index, and its summary. Ctrl-C with a
    store raises `SweepInterrupted` once the finished chunks are kept."""
    if resume and store is None:
        raise InputError(None, "--resume", "needs the output directory (--out) to resume")
    check_chunk_size(chunk_size)
    if store is None:
        return _run(plan, executor, None, [], chunk_size, progress)
    store.open(plan, resume=resume)
    try:
        kept = kept_rows(plan, store) if resume else []
        return _run(plan, executor, store, kept, chunk_size, progress)
    finally:
        store.close()


def _run(
    plan: SweepPlan,
    executor: Executor,
    store: SweepStore | None,
    kept: list[dict[str, Any]],
    chunk_size: int | None,
    progress: Callable[[int, int], None] | None,
) -> tuple[pa.Table, dict[str, Any]]:
    done = frozenset(int(r["run"]) for r in kept)
    finished = [len(done)]

    def keep(rows: list[dict[str, Any]]) -> None:
        if store is not None:
            store.keep(plan, rows)
        finished[0] += len(rows)

    try:
        rows = execute(
            plan, executor, chunk_size=chunk_size, done=done, on_rows=keep, progress=progress
        )
    except KeyboardInterrupt as exc:
        if store is None:
            raise
        raise SweepInterrupted(store.out, finished[0], plan.n, signal=exc) from None
    except ChunkLost as exc:
        if store is None:
            raise
        raise SweepUnfinished(store.out, finished[0], plan.n, str(exc)) from exc
    table = plan.table(kept + rows)
    if not np.array_equal(table.column("run").to_numpy(), np.arange(plan.n)):
        raise RuntimeError(f"the sweep's rows are not runs 0..{plan.n - 1} once each")
    try:
        summary = summarize(plan, table)
        if store is not None:
            summary = store.finish(plan, table, summary)
    except (InputError, OSError):  # bad input, a full disk: the caller's to report
        raise
    except Exception as exc:
        if store is None:
            raise
        # The runs are done and kept; the store published nothing (it publishes whole).
        why = f"the sweep's statistics or figures failed ({type(exc).__name__}: {one_line(exc)})"
        raise SweepUnfinished(store.out, plan.n, plan.n, why) from exc
    return table, summary
