"""A sweep's directory (sim/outputs/sweep_files.py): a sweep under way holds its state, its
lock and its finished chunks in `.work/`, each carrying the sweep's identity; `finish`
publishes the results, summary, figures and worst cases whole; what a sweep may replace; and
each worst case, a scenario file that reruns alone to its row."""

from __future__ import annotations

import json
import shlex
import shutil
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from sim.api import load_scenario, run_scenario, sweep_plan
from sim.cli import main
from sim.errors import InputError
from sim.outputs.sweep_files import (
    CHUNKS_DIR,
    FIGURES_DIR,
    RESULTS_NAME,
    STATE_NAME,
    SUMMARY_NAME,
    WORK_DIR,
    WORST_DIR,
    SweepDir,
    is_sweep_directory,
    json_text,
    write_run_scenario,
)
from sim.study.sweep.chunks import run_outputs
from sim.study.sweep.drive import identity_of
from sim.study.sweep.stats import summarize


def test_a_worst_case_reruns_alone_to_its_row(sweep_reference, capsys):
    out, table = sweep_reference
    summary = json.loads((out / "summary.json").read_text())
    worst = summary["worst"][0]
    row = table.to_pylist()[worst["run"]]
    result = run_scenario(load_scenario(worst["scenario_file"]))
    for key, value in run_outputs(result).items():
        assert row[key] == value or (value != value and row[key] != row[key]), key
    # The printed command is `auvsim run FILE --out DIR_worst/<run>`; it runs as written,
    # beside the sweep: the sweep's directory is still a sweep's, to replace or resume.
    words = shlex.split(worst["command"])
    assert words[:2] == ["auvsim", "run"]
    run_dir = Path(words[4])
    assert run_dir.parent == out.parent / f"{out.name}_worst"
    try:
        assert main([*words[1:], "--no-rrd"]) == 0
        capsys.readouterr()
        # The run simulated the perturbed vehicle (its summary lists the values used).
        values = json.loads((run_dir / "summary.json").read_text())["parameters"]["values"]
        assert values["damping"]["Z_w"] == row["input.damping.Z_w"] != -0.0899944
        assert values["rigid_body"]["y_G"] == row["input.rigid_body.y_G"]
        assert is_sweep_directory(out)
    finally:
        shutil.rmtree(run_dir.parent, ignore_errors=True)


# --- the directory, step by step (no simulation: the reference sweep's rows) -------------------
@pytest.fixture
def plan(sweep_dir):
    return sweep_plan(sweep_dir / "mc.toml")


def test_a_sweep_under_way_holds_its_state_and_its_lock(plan, tmp_path):
    out = tmp_path / "deep" / "sweep"
    store = SweepDir(out)
    store.open(plan, resume=False)
    try:
        state = json.loads((out / WORK_DIR / STATE_NAME).read_text())
        assert state["spec_hash"] == plan.spec_hash() == store.state()["spec_hash"]
        assert store.state_path() == out / WORK_DIR / STATE_NAME
        other = SweepDir(out)
        with pytest.raises(InputError, match="is in use by another sweep") as info:
            other.open(plan, resume=False)
        assert info.value.key == "--out"
    finally:
        store.close()
    again = SweepDir(out)
    again.open(plan, resume=True)  # the lock was let go
    again.close()


def test_kept_chunks_read_back_as_this_sweeps_rows(plan, sweep_reference, tmp_path):
    _, reference = sweep_reference
    rows = reference.to_pylist()
    store = SweepDir(tmp_path / "s")
    store.open(plan, resume=False)
    store.keep(plan, rows[2:4])
    store.keep(plan, rows[0:1])
    store.close()
    chunks = sorted(p.name for p in (tmp_path / "s" / WORK_DIR / CHUNKS_DIR).iterdir())
    assert chunks == ["runs-0000000-1.parquet", "runs-0000002-2.parquet"]
    kept = store.kept_tables()
    assert [p.name for p, _ in kept] == chunks
    for _, table in kept:
        assert identity_of(table) == plan.spec_hash()
    assert kept[1][1].equals(plan.table(rows[2:4]))
    # A fresh sweep there would drop them: it is refused, naming --resume.
    fresh = SweepDir(tmp_path / "s")
    with pytest.raises(InputError, match=r"holds 2 finished chunks of an unfinished sweep") as info:
        fresh.open(plan, resume=False)
    assert info.value.key == "--resume"
    fresh.close()


def test_finish_publishes_the_sweep_whole(plan, sweep_reference, tmp_path):
    _, reference = sweep_reference
    out = tmp_path / "s"
    store = SweepDir(out)
    store.open(plan, resume=False)
    store.keep(plan, reference.to_pylist())
    summary = store.finish(plan, reference, summarize(plan, reference))
    store.close()
    assert not (out / WORK_DIR).exists()  # the work went with the old content
    assert sorted(p.name for p in out.iterdir()) == sorted(
        [FIGURES_DIR, RESULTS_NAME, STATE_NAME, SUMMARY_NAME, WORST_DIR]
    )
    published = pq.read_table(out / RESULTS_NAME)
    assert published.equals(reference) and identity_of(published) == plan.spec_hash()
    assert json.loads((out / SUMMARY_NAME).read_text())["runs"]["total"] == 4
    assert json.loads((out / STATE_NAME).read_text())["spec_hash"] == plan.spec_hash()
    assert summary["files"]["results"] == str(out / RESULTS_NAME)
    assert all(
        Path(f).parent == out / FIGURES_DIR and Path(f).is_file() for f in summary["figures"]
    )
    assert is_sweep_directory(out)
    # A finished sweep resumed reads its published table back.
    assert [p.name for p, _ in SweepDir(out).kept_tables()] == [RESULTS_NAME]


def test_what_a_sweep_may_replace(tmp_path):
    assert is_sweep_directory(tmp_path)  # empty
    (tmp_path / RESULTS_NAME).write_bytes(b"x")
    (tmp_path / FIGURES_DIR).mkdir()
    (tmp_path / FIGURES_DIR / "a.png").write_bytes(b"x")
    assert is_sweep_directory(tmp_path)
    (tmp_path / FIGURES_DIR / "notes.txt").write_text("mine")
    assert not is_sweep_directory(tmp_path)
    with pytest.raises(InputError, match="--out: exists and is not a previous sweep directory"):
        SweepDir(tmp_path).check()
    assert not is_sweep_directory(tmp_path / "missing")


def test_a_worst_run_is_a_scenario_that_extends_the_base_with_its_overrides(plan, tmp_path):
    path = write_run_scenario(plan, 2, tmp_path / "worst", note="a test")
    text = path.read_text()
    assert text.startswith(f"# Run 2 of sweep mc ({plan.spec.path}): a test.")
    sc = load_scenario(path)
    planned = plan.scenario(2)
    assert sc.name == planned.name == plan.run_name(2)
    assert sc.initial == planned.initial and sc.vehicle == planned.vehicle
    assert json_text({"a": float("nan"), "b": [1.0, float("inf")]}) == (
        '{\n  "a": null,\n  "b": [\n    1.0,\n    null\n  ]\n}\n'
    )
