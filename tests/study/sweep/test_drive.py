"""A sweep from start to end (sim/study/sweep/drive.py): an interrupted sweep resumed gives
the same table, and a resume refuses another sweep."""

from __future__ import annotations

from pathlib import Path

import pytest

from sim.api import sweep, sweep_plan
from sim.errors import InputError
from sim.outputs.sweep_files import CHUNKS_DIR, WORK_DIR
from sim.study.sweep.drive import IDENTITY_KEY, SweepInterrupted, identity_of, run_sweep
from tests.conftest import SWEEP_MC
from tests.study.sweep.conftest import write
from tests.study.test_executors import Canned


def test_interrupt_then_resume_gives_the_same_table(sweep_dir, sweep_reference):
    _, table = sweep_reference
    out = sweep_dir / "interrupted"

    def stop_after_two(done, total):
        if done >= 2:
            raise KeyboardInterrupt

    with pytest.raises(SweepInterrupted) as info:
        sweep(sweep_dir / "mc.toml", out=out, workers=1, chunk_size=1, progress=stop_after_two)
    assert (info.value.done, info.value.total) == (2, 4)
    assert len(list((out / WORK_DIR / CHUNKS_DIR).glob("*.parquet"))) == 2
    assert not (out / "results.parquet").exists()
    # Without --resume the kept runs are not silently dropped.
    with pytest.raises(InputError, match="--resume"):
        sweep(sweep_dir / "mc.toml", out=out, workers=1)
    seen = []
    resumed = sweep(
        sweep_dir / "mc.toml", out=out, workers=1, resume=True, progress=lambda d, t: seen.append(d)
    )
    assert seen[0] == 2  # it starts from the two kept runs
    assert resumed.equals(table)
    assert (out / "results.parquet").read_bytes() == (
        sweep_dir / "ref" / "results.parquet"
    ).read_bytes()
    assert not (out / WORK_DIR / CHUNKS_DIR).exists()


def test_resume_refuses_another_sweep(sweep_dir, sweep_reference):
    other = write(sweep_dir, "other.toml", SWEEP_MC.replace("seed = 3", "seed = 4"))
    with pytest.raises(InputError, match="holds another sweep"):
        sweep(other, out=sweep_dir / "ref", workers=1, resume=True)


# --- the drive with a store of its own, without simulations ------------------------------------
class Store:
    """A sweep store in memory, recording what the drive asks of it."""

    def __init__(self, out: Path, state=None, kept=()) -> None:
        self.out = out
        self._state = state
        self.kept = list(kept)
        self.calls: list[str] = []
        self.finished = None

    def open(self, plan, *, resume):
        self.calls.append(f"open resume={resume}")

    def state(self):
        return self._state

    def state_path(self):
        return self.out / "sweep.json"

    def kept_tables(self):
        return self.kept

    def keep(self, plan, rows):
        self.calls.append(f"keep {[r['run'] for r in rows]}")

    def finish(self, plan, table, summary):
        self.finished = table
        self.calls.append("finish")
        return {**summary, "written": True}

    def close(self):
        self.calls.append("close")


def _identified(plan, rows):
    table = plan.table(rows)
    return table.replace_schema_metadata({IDENTITY_KEY: plan.spec_hash().encode()})


@pytest.fixture
def plan(sweep_dir):
    return sweep_plan(sweep_dir / "mc.toml")


def test_a_fresh_sweep_keeps_each_chunk_and_publishes_the_table(plan, sweep_reference, tmp_path):
    _, reference = sweep_reference
    store = Store(tmp_path)
    table, summary = run_sweep(plan, Canned(reference), store=store, chunk_size=2)
    assert table.equals(reference) and store.finished.equals(reference)
    assert store.calls == ["open resume=False", "keep [0, 1]", "keep [2, 3]", "finish", "close"]
    assert summary["written"] is True
    alone, _ = run_sweep(plan, Canned(reference))  # without a store: the same table
    assert alone.equals(reference)


def test_a_resume_runs_only_what_is_not_kept(plan, sweep_reference, tmp_path):
    _, reference = sweep_reference
    rows = reference.to_pylist()
    kept = [
        (tmp_path / "a.parquet", _identified(plan, [rows[0], rows[2]])),
        (tmp_path / "b.parquet", _identified(plan, [rows[2]])),
    ]
    store = Store(tmp_path, state=plan.describe(), kept=kept)
    canned = Canned(reference)
    seen = []
    table, _ = run_sweep(
        plan, canned, store=store, resume=True, chunk_size=1, progress=lambda d, n: seen.append(d)
    )
    assert canned.chunks == [[1], [3]] and seen[0] == 2
    assert table.equals(reference)


@pytest.mark.parametrize(
    "what",
    [
        "none",
        "another_sweep",
        "another_identity",
        "a_foreign_run",
        "other_columns",
        "the_run_count",
        "a_negative_run",
        "another_sweeps_identity",
    ],
)
def test_a_resume_refuses_what_is_not_this_sweeps(plan, sweep_reference, tmp_path, what):
    _, reference = sweep_reference
    rows = reference.to_pylist()
    state, kept = plan.describe(), [(tmp_path / "c.parquet", _identified(plan, rows[:1]))]
    needle = ""
    if what == "none":
        state, needle = None, "holds no sweep to resume"
    elif what == "another_sweep":
        state, needle = {**state, "spec_hash": "0" * 24}, "holds another sweep"
    elif what == "another_identity":
        kept = [(tmp_path / "c.parquet", plan.table(rows[:1]))]
        needle = "holds rows of another sweep"
    elif what == "a_foreign_run":
        kept = [(tmp_path / "c.parquet", _identified(plan, [{**rows[0], "run": 7}]))]
        needle = "holds run 7, not one of this sweep's"
    elif what == "the_run_count":  # one past the last run (runs are 0 .. n - 1)
        kept = [(tmp_path / "c.parquet", _identified(plan, [rows[0], {**rows[1], "run": plan.n}]))]
        needle = f"c.parquet: --resume: holds run {plan.n}, not one of this sweep's"
    elif what == "a_negative_run":
        kept = [(tmp_path / "c.parquet", _identified(plan, [{**rows[0], "run": -1}]))]
        needle = "holds run -1, not one of this sweep's"
    elif what == "another_sweeps_identity":  # rows carrying another sweep's digest, not none
        other = plan.table(rows[:1]).replace_schema_metadata({IDENTITY_KEY: b"0" * 24})
        kept = [(tmp_path / "c.parquet", other)]
        needle = "c.parquet: --resume: holds rows of another sweep"
    else:
        kept = [(tmp_path / "c.parquet", _identified(plan, rows[:1]).drop_columns(["contacts"]))]
        needle = "its columns are not this sweep's"
    store = Store(tmp_path, state=state, kept=kept)
    with pytest.raises(InputError, match=needle) as info:
        run_sweep(plan, Canned(reference), store=store, resume=True)
    assert info.value.key == "--resume"
    assert store.calls[-1] == "close"  # the place is let go whatever happened


def test_an_interrupted_sweep_says_how_much_it_kept(plan, sweep_reference, tmp_path):
    _, reference = sweep_reference

    class Interrupted(Canned):
        def run(self, fn, tasks, on_result):
            on_result(0, [self.outputs[i] for i, _, _ in tasks[0].runs])
            raise KeyboardInterrupt

    store = Store(tmp_path)
    with pytest.raises(SweepInterrupted) as info:
        run_sweep(plan, Interrupted(reference), store=store, chunk_size=1)
    assert (info.value.done, info.value.total, info.value.out) == (1, 4, tmp_path)
    assert isinstance(info.value.signal, KeyboardInterrupt)
    assert store.calls == ["open resume=False", "keep [0]", "close"]
    with pytest.raises(KeyboardInterrupt) as plain:
        run_sweep(plan, Interrupted(reference), chunk_size=1)  # no store: nothing kept to say
    assert not isinstance(plain.value, SweepInterrupted)


def test_bad_options_before_any_work(plan, sweep_reference, tmp_path):
    _, reference = sweep_reference
    with pytest.raises(InputError, match=r"--resume: needs the output directory"):
        run_sweep(plan, Canned(reference), resume=True)
    store = Store(tmp_path)
    with pytest.raises(InputError, match=r"--chunk-size: must be at least 1"):
        run_sweep(plan, Canned(reference), store=store, chunk_size=0)
    assert store.calls == []  # refused before the store was opened
    assert identity_of(_identified(plan, [])) == plan.spec_hash()
    assert identity_of(plan.table([])) is None


def test_a_failure_after_the_runs_keeps_them_and_publishes_nothing(plan, sweep_reference, tmp_path):
    """The statistics or the figures failing (a bug) is `SweepUnfinished`: every run kept,
    the store's place let go, nothing published; bad input from the store stays bad input."""
    from sim.study.sweep.drive import SweepUnfinished

    _, reference = sweep_reference

    class Failing(Store):
        def finish(self, plan, table, summary):
            self.calls.append("finish")
            raise ValueError("Too many bins for data range")

    store = Failing(tmp_path)
    with pytest.raises(SweepUnfinished) as info:
        run_sweep(plan, Canned(reference), store=store, chunk_size=2)
    assert (info.value.done, info.value.total, info.value.out) == (4, 4, tmp_path)
    assert "(ValueError: Too many bins for data range)" in info.value.why
    assert store.calls == ["open resume=False", "keep [0, 1]", "keep [2, 3]", "finish", "close"]

    class Refusing(Store):
        def finish(self, plan, table, summary):
            raise InputError(self.out, "--out", "cannot be written: No space left on device")

    with pytest.raises(InputError, match="No space left"):
        run_sweep(plan, Canned(reference), store=Refusing(tmp_path))


def test_a_dead_worker_keeps_the_finished_chunks_and_names_its_chunk(
    plan, sweep_reference, tmp_path
):
    from sim.study.executors import ChunkLost, WorkerDied
    from sim.study.sweep.drive import SweepUnfinished

    _, reference = sweep_reference

    class Dying(Canned):
        def run(self, fn, tasks, on_result):
            on_result(0, [self.outputs[i] for i, _, _ in tasks[0].runs])
            raise WorkerDied(1, "exit code 7")

    store = Store(tmp_path)
    with pytest.raises(SweepUnfinished) as info:
        run_sweep(plan, Dying(reference), store=store, chunk_size=2)
    assert (info.value.done, info.value.total) == (2, 4)
    assert (
        info.value.why
        == "a worker process died (exit code 7) running chunk 2 of 2 (2 runs from 2 to 3)"
    )
    assert store.calls == ["open resume=False", "keep [0, 1]", "close"]
    with pytest.raises(ChunkLost) as lost:  # without a store: nothing kept to say
        run_sweep(plan, Dying(reference), chunk_size=2)
    assert lost.value.runs == (2, 3)
