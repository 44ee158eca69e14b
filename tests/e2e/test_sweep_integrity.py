"""A sweep's directory through the command line, when its files are not what they should be
or two commands want it: a junk or an empty chunk, a junk results table, a state that is not a
sweep's, two sweeps at once on one --out, and a finished sweep resumed. Each is one line naming
the file (or --out), exit 2, and nothing kept is lost; a finished sweep resumed gives its table
again without a simulation."""

from __future__ import annotations

import contextlib
import io
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from sim.api import sweep_plan
from sim.cli import main
from sim.outputs.kinds import CHUNKS_DIR, RESULTS_NAME, STATE_NAME, WORK_DIR
from sim.outputs.sweep_files import with_identity
from tests.conftest import ROOT


def _sweep(sweep_dir: Path, out: Path, *extra: str) -> tuple[int, str, str]:
    args = ["sweep", str(sweep_dir / "mc.toml"), "--out", str(out), "--workers", "1", *extra]
    err, stdout = io.StringIO(), io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(stdout):
        code = main(args)
    return code, stdout.getvalue(), err.getvalue()


def _listing(root: Path) -> dict[str, bytes | None]:
    return {
        str(p.relative_to(root)): (None if p.is_dir() else p.read_bytes())
        for p in sorted(root.rglob("*"))
    }


@pytest.fixture
def interrupted(sweep_dir, sweep_reference, tmp_path) -> Path:
    """The reference sweep as if stopped after its first two chunks: .work/ with the state
    and two chunk files of its own."""
    out = tmp_path / "sweep"
    from sim.api import sweep
    from sim.study.sweep.drive import SweepInterrupted

    def stop(done, total):
        if done >= 2:
            raise KeyboardInterrupt

    with pytest.raises(SweepInterrupted):
        sweep(sweep_dir / "mc.toml", out=out, workers=1, chunk_size=1, progress=stop)
    assert len(list((out / WORK_DIR / CHUNKS_DIR).iterdir())) == 2
    return out


@pytest.mark.parametrize("damage", ["junk chunk", "empty chunk", "junk state"])
def test_damaged_work_is_one_line_exit_2_naming_the_file_and_nothing_is_lost(
    sweep_dir, interrupted, damage
):
    chunks = sorted((interrupted / WORK_DIR / CHUNKS_DIR).iterdir())
    if damage == "junk chunk":
        bad = chunks[0]
        bad.write_bytes(b"PAR1 this is not a parquet file")
    elif damage == "empty chunk":
        bad = chunks[0]
        bad.write_bytes(b"")
    else:
        bad = interrupted / WORK_DIR / STATE_NAME
        bad.write_text('{"not": "a sweep"}', encoding="utf-8")
    before = _listing(interrupted)
    code, printed, err = _sweep(sweep_dir, interrupted, "--resume")
    assert code == 2 and printed == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and bad.name in lines[0] and "--resume" in lines[0], err
    assert _listing(interrupted) == before  # the kept chunks and the damaged file as they were


def test_a_junk_results_table_of_a_finished_sweep_is_exit_2_on_resume(
    sweep_dir, sweep_reference, tmp_path
):
    out = tmp_path / "done"
    assert _sweep(sweep_dir, out)[0] == 0
    (out / RESULTS_NAME).write_bytes(b"garbage")
    before = _listing(out)
    code, _, err = _sweep(sweep_dir, out, "--resume")
    assert code == 2 and RESULTS_NAME in err and len(err.strip().splitlines()) == 1, err
    assert _listing(out) == before


def test_a_finished_sweep_resumed_gives_its_table_again_without_simulating(
    sweep_dir, sweep_reference, tmp_path, monkeypatch
):
    ref_out, _ = sweep_reference
    out = tmp_path / "done"
    shutil.copytree(ref_out, out)
    import sim.study.executors as executors

    def no_runs(*args, **kwargs):
        raise AssertionError("a finished sweep was simulated again")

    monkeypatch.setattr(executors, "run_chunk", no_runs)
    code, _, err = _sweep(sweep_dir, out, "--resume")
    assert code == 0, err
    assert (out / RESULTS_NAME).read_bytes() == (ref_out / RESULTS_NAME).read_bytes()


def test_two_sweeps_on_one_directory_one_is_refused_at_once_and_nothing_is_lost(
    sweep_dir, sweep_reference, tmp_path
):
    """The second (a fresh sweep or a resume) is refused while the first holds the lock; the
    first finishes with the reference table."""
    ref_out, _ = sweep_reference
    out = tmp_path / "shared"
    cmd = [sys.executable, "-m", "sim.cli", "sweep", str(sweep_dir / "mc.toml")]
    cmd += ["--out", str(out), "--workers", "1", "--chunk-size", "1"]
    first = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 120
        while not (out / WORK_DIR / STATE_NAME).is_file():  # it holds the lock by then
            assert first.poll() is None and time.monotonic() < deadline, first.stderr.read()
            time.sleep(0.05)
        for extra in ((), ("--resume",)):
            t0 = time.monotonic()
            code, _, err = _sweep(sweep_dir, out, *extra)
            assert code == 2 and "is in use by another sweep" in err, err
            assert time.monotonic() - t0 < 30  # at once, not after the first is done
        assert first.wait(timeout=300) == 0, first.stderr.read()
    finally:
        if first.poll() is None:
            first.kill()
        first.stdout.close()
        first.stderr.close()
    assert (out / RESULTS_NAME).read_bytes() == (ref_out / RESULTS_NAME).read_bytes()
    assert not (out / WORK_DIR).exists()
    assert os.listdir(out)  # published whole


@pytest.mark.parametrize(
    ("damage", "needle"),
    [
        ("a run one past the last", "holds run 4, not one of this sweep's"),
        ("another sweep's identity", "holds rows of another sweep (its identity differs)"),
    ],
)
def test_kept_rows_past_the_last_run_or_of_another_sweep_are_refused_naming_the_file(
    sweep_dir, interrupted, damage, needle
):
    """Runs are 0 .. n - 1: a kept row numbered n (4 here) is refused, as is a chunk that
    carries another sweep's identity (not only one that carries none); one line naming the
    chunk, exit 2, and the kept files as they were."""
    plan = sweep_plan(sweep_dir / "mc.toml")
    chunk = sorted((interrupted / WORK_DIR / CHUNKS_DIR).iterdir())[-1]
    table = pq.read_table(chunk)
    if damage == "a run one past the last":
        rows = table.to_pylist()
        rows[0]["run"] = plan.n
        damaged = with_identity(plan.table(rows), plan.spec_hash())
    else:
        damaged = with_identity(table, "f" * len(plan.spec_hash()))
    pq.write_table(damaged, chunk)
    before = _listing(interrupted)
    code, printed, err = _sweep(sweep_dir, interrupted, "--resume")
    assert code == 2 and printed == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and f"{chunk.name}: --resume: {needle}" in lines[0], err
    assert _listing(interrupted) == before


def test_a_published_table_of_another_sweep_is_refused_on_resume(
    sweep_dir, sweep_reference, tmp_path
):
    ref_out, _ = sweep_reference
    out = tmp_path / "done"
    shutil.copytree(ref_out, out)
    pq.write_table(with_identity(pq.read_table(out / RESULTS_NAME), "0" * 24), out / RESULTS_NAME)
    before = _listing(out)
    code, _, err = _sweep(sweep_dir, out, "--resume")
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert f"{RESULTS_NAME}: --resume: holds rows of another sweep" in err
    assert _listing(out) == before
