"""`auvsim sweep` (sim/cli/sweep.py): Ctrl-C keeps the finished chunks and says how to
resume; a worker that dies, and a failure in the statistics or figures, keep them too (exit 3,
one line, nothing published); a controller's SystemExit is a failed run; what it prints."""

from __future__ import annotations

import io
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from sim.api import sweep
from sim.cli import main
from sim.cli.sweep import CHECKING_SHOWN_FROM, EXIT_STOPPED_SHORT, checking_printer, status_counts
from sim.outputs import sweep_files
from sim.outputs.sweep_files import CHUNKS_DIR, RESULTS_NAME, SUMMARY_NAME, WORK_DIR
from tests.conftest import ROOT, SCENARIOS, SWEEP_MC, WANDERS


def test_ctrl_c_on_the_command_line_keeps_the_finished_chunks(sweep_dir, sweep_reference):
    _, table = sweep_reference
    out = sweep_dir / "sigint"
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    cmd = [
        sys.executable,
        "-m",
        "sim.cli",
        "sweep",
        str(sweep_dir / "mc.toml"),
        "--out",
        str(out),
        "--workers",
        "2",
        "--chunk-size",
        "1",
    ]
    proc = subprocess.Popen(
        cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    try:
        deadline = time.monotonic() + 120
        while not list((out / WORK_DIR / CHUNKS_DIR).glob("*.parquet")) and proc.poll() is None:
            assert time.monotonic() < deadline, "no chunk finished"
            time.sleep(0.05)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    if proc.returncode == 0:
        pytest.skip("the sweep finished before the interrupt arrived")
    assert proc.returncode == 130, err
    assert "--resume" in err and "runs kept in" in err
    kept = list((out / WORK_DIR / CHUNKS_DIR).glob("*.parquet"))
    # At least the chunk seen before the interrupt (the rest may have finished meanwhile:
    # the runs are short); resuming completes the same table.
    assert 1 <= len(kept) <= 4
    assert sweep(sweep_dir / "mc.toml", out=out, workers=1, resume=True).equals(table)


# --- a user's controller that ends its process, or raises SystemExit, in one run ---------------
_CONTROLLER = """
import math
import os
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).parent


def make(spec):
    def control(m, cmd):
        # The run that starts at 90 deg (the others start at or below 80 deg), from 0.5 s.
        if m.t[0] >= 0.5 and np.any(m.psi > math.radians(85.0)):
            if (HERE / "die").exists():
                os._exit(7)
            if (HERE / "exit").exists():
                sys.exit(0)
        n = np.full((spec.n_vehicles, 4), 3.0)
        return np.clip(n, spec.n_min_rps[:, None], spec.n_max_rps[:, None])

    return control
"""
_USER_BASE = f"""
extends = "{(SCENARIOS / "tank_test.toml").as_posix()}"
name = "user"
[controller]
type = "python"
entry = "ctl.py:make"
[run]
duration_s = 1.0
"""
_USER_SWEEP = """
schema = "auvsim.sweep/1"
name = "user"
base = "base.toml"
[sampling]
method = "grid"
[initial.psi_deg]
values = [60.0, 70.0, 80.0, 90.0]
"""


@pytest.fixture(scope="module")
def user_sweep(tmp_path_factory) -> Path:
    """A sweep of four 1 s runs of a user's controller (ctl.py) that, in run 3, calls
    os._exit(7) while the file `die` exists and sys.exit(0) while `exit` does; with neither,
    its published reference in `ref/`."""
    folder = tmp_path_factory.mktemp("user_sweep")
    (folder / "ctl.py").write_text(_CONTROLLER, encoding="utf-8")
    (folder / "base.toml").write_text(_USER_BASE, encoding="utf-8")
    (folder / "sweep.toml").write_text(_USER_SWEEP, encoding="utf-8")
    assert (
        main(["sweep", str(folder / "sweep.toml"), "--out", str(folder / "ref"), "--workers", "1"])
        == 0
    )
    return folder


def _sweep_cli(capsys, sweep_file: Path, out: Path, *options: str) -> tuple[int, str, str]:
    code = main(["sweep", str(sweep_file), "--out", str(out), *options])
    printed = capsys.readouterr()
    return code, printed.out, printed.err


# The one line of a sweep whose worker died in run 3 (the last chunk: chunk k of k).
_DIED = re.compile(
    r"auvsim: error: a worker process died \(exit code 7\) running chunk (\d) of \1 \(run 3\); "
    r"(\d) of 4 runs kept in (.+); finish them with: auvsim sweep .+ --out \3 --resume"
)


def test_a_dead_worker_names_its_chunk_and_keeps_the_finished_ones(user_sweep, capsys, tmp_path):
    """Run 3's controller calls os._exit(7) in its worker: one line naming its chunk, exit 3,
    the chunks that finished kept (the other worker's chunk may have been stopped with the
    pool), nothing published; resumed while it still dies, the same (its last chunk runs in a
    worker too: not this process's end); resumed once it no longer does, the sweep's table."""
    out = tmp_path / "died"
    marker = user_sweep / "die"
    options = ("--workers", "2", "--chunk-size", "1")

    def kept() -> list[str]:
        return sorted(p.name for p in (out / WORK_DIR / CHUNKS_DIR).iterdir())

    marker.touch()
    try:
        seen: list[str] = []
        for resume in ((), ("--resume",)):
            code, printed, err = _sweep_cli(
                capsys, user_sweep / "sweep.toml", out, *options, *resume
            )
            assert code == EXIT_STOPPED_SHORT == 3 and printed == ""
            lines = err.strip().splitlines()
            assert len(lines) == 1, err
            said = _DIED.fullmatch(lines[0])
            assert said is not None, err
            assert int(said.group(1)) == 4 - len(seen)  # the last of the chunks left to run
            assert int(said.group(2)) == len(kept()) and Path(said.group(3)) == out
            assert set(seen) <= set(kept()) <= {f"runs-000000{i}-1.parquet" for i in range(3)}
            assert sorted(p.name for p in out.iterdir()) == [WORK_DIR]  # nothing published
            seen = kept()
    finally:
        marker.unlink()
    code, printed, err = _sweep_cli(capsys, user_sweep / "sweep.toml", out, *options, "--resume")
    assert code == 0, err
    assert (out / RESULTS_NAME).read_bytes() == (user_sweep / "ref" / RESULTS_NAME).read_bytes()


# One run a chunk: a batch's controller is one object, so its failure is every run's of it.
@pytest.mark.parametrize("workers", ["1", "2"])
def test_a_controller_that_raises_system_exit_is_a_failed_run(
    user_sweep, capsys, tmp_path, workers
):
    """sys.exit(0) in run 3's controller at 0.5 s neither ends the command nor stops the
    sweep, in this process or in a worker: that run is a row with status `failed`, and the
    printed count gives every status that occurs, summing to the total."""
    marker = user_sweep / "exit"
    marker.touch()
    try:
        options = ("--workers", workers, "--chunk-size", "1")
        code, printed, err = _sweep_cli(
            capsys, user_sweep / "sweep.toml", tmp_path / "exit", *options
        )
    finally:
        marker.unlink()
    assert code == 0, err
    assert printed.splitlines()[0] == "user: 4 runs (3 ok, 1 failed)"
    table = pq.read_table(tmp_path / "exit" / RESULTS_NAME)
    assert table.column("status").to_pylist() == ["ok", "ok", "ok", "failed"]
    message = table.column("message").to_pylist()[3]
    assert "ctl.py:make" in message and "SystemExit" in message and "t = 0.500 s" in message


def test_the_count_names_every_status_that_occurs():
    runs = {"total": 6, "ok": 3, "diverged": 0, "failed": 3, "invalid": 0}
    assert status_counts(runs) == "6 runs (3 ok, 3 failed)"
    runs = {"total": 7, "ok": 1, "diverged": 2, "failed": 1, "invalid": 3}
    assert status_counts(runs) == "7 runs (1 ok, 2 diverged, 1 failed, 3 invalid)"


# --- statistics and figures: any finite data, and a failure there publishes nothing ------------
def test_a_spread_of_a_few_ulps_gives_its_statistics_and_figures(sweep_dir, capsys, tmp_path):
    """An enormous truncate_sd over a tiny sd: four runs whose minimum clearances differ by a
    few ulps, which numpy would not cut into histogram bins (exit 1 with a traceback and an
    empty directory before)."""
    text = SWEEP_MC.split("[pmm]")[0].replace('name = "mc"', 'name = "ulps"') + (
        '[initial.psi_deg]\ndist = "normal"\nsd = 1e-13\ntruncate_sd = 1e12\nmode = "absolute"\n'
    )
    path = sweep_dir / "ulps.toml"
    path.write_text(text, encoding="utf-8")
    out = tmp_path / "ulps"
    assert main(["sweep", str(path), "--out", str(out), "--workers", "1"]) == 0, capsys.readouterr()
    summary = json.loads((out / SUMMARY_NAME).read_text())
    floor = summary["clearance"]["basin_floor"]
    assert floor["histogram"]["counts"] == [4]
    assert floor["max"] - floor["min"] < 1e-12 * floor["max"]  # a spread of ulps, not zero
    assert floor["max"] > floor["min"]
    assert (out / "figures" / "clearance_histograms.png").stat().st_size > 1000


def test_a_failure_in_the_figures_publishes_nothing_and_keeps_the_runs(
    sweep_dir, sweep_reference, capsys, tmp_path, monkeypatch
):
    ref_out, _ = sweep_reference
    out = tmp_path / "figs"

    def broken(*args, **kwargs):
        raise ValueError("Too many bins for data range. Cannot create 5 finite-sized bins.")

    monkeypatch.setattr(sweep_files, "clearance_histograms", broken)
    code, printed, err = _sweep_cli(capsys, sweep_dir / "mc.toml", out, "--workers", "1")
    assert code == 3 and printed == "", err
    assert err.count("\n") == 1 and "statistics or figures failed (ValueError: Too many bins" in err
    assert "4 of 4 runs kept in" in err and err.strip().endswith("--resume")
    assert sorted(p.name for p in out.iterdir()) == [WORK_DIR]  # nothing published
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no staging left
    monkeypatch.undo()
    code, _, err = _sweep_cli(capsys, sweep_dir / "mc.toml", out, "--workers", "1", "--resume")
    assert code == 0, err
    assert (out / RESULTS_NAME).read_bytes() == (ref_out / RESULTS_NAME).read_bytes()


def test_the_check_of_a_large_sweep_shows_its_progress_on_a_terminal(monkeypatch):
    class Terminal(io.StringIO):
        def isatty(self):
            return True

    monkeypatch.setattr(sys, "stderr", Terminal())
    show = checking_printer()
    for done in (1000, CHECKING_SHOWN_FROM):
        show(done, CHECKING_SHOWN_FROM)
    show(4, 4)  # a small sweep is checked in no time: no line
    assert sys.stderr.getvalue() == (
        f"\rchecking the runs: 1000/{CHECKING_SHOWN_FROM}   "
        f"\rchecking the runs: {CHECKING_SHOWN_FROM}/{CHECKING_SHOWN_FROM}   \n"
    )
    monkeypatch.setattr(sys, "stderr", io.StringIO())
    assert checking_printer() is None  # not a terminal: quiet
    shown = f"{CHECKING_SHOWN_FROM:,}".replace(",", " ")
    assert f"a sweep of {shown} runs or more shows" in (ROOT / "docs" / "sweeps.md").read_text()


def test_a_relative_out_is_where_it_was_checked_whatever_the_controller_does(
    tmp_path, monkeypatch, capsys
):
    """With one worker the runs' user code is in this process: its os.chdir moves neither the
    sweep's files nor what they say of them (summary.json names them as the user typed
    --out)."""
    (tmp_path / "wander.py").write_text(WANDERS, encoding="utf-8")
    base = _USER_BASE.replace("ctl.py:make", "wander.py:make")
    (tmp_path / "base.toml").write_text(base, encoding="utf-8")
    (tmp_path / "sweep.toml").write_text(_USER_SWEEP, encoding="utf-8")
    monkeypatch.chdir(tmp_path)
    code, printed, err = _sweep_cli(capsys, Path("sweep.toml"), Path("runs/s"), "--workers", "1")
    assert code == 0, err
    assert printed.splitlines()[-1] == "  -> runs/s"
    summary = json.loads((tmp_path / "runs" / "s" / SUMMARY_NAME).read_text(encoding="utf-8"))
    assert summary["files"] == {"results": f"runs/s/{RESULTS_NAME}"}
    assert all(f.startswith("runs/s/figures/") for f in summary["figures"])
    assert not (tmp_path / "elsewhere" / "runs").exists()


# --- quick variants of the base: --set KEY=VALUE and --duration S -----------------------------
def test_set_and_duration_change_the_base_of_every_run_and_the_worst_files_keep_them(
    sweep_dir, sweep_reference, tmp_path, capsys
):
    out = tmp_path / "variant"
    given = ("--duration", "3.5", "--set", "checks.surface_from_s=1.0")
    args = ["sweep", str(sweep_dir / "mc.toml"), "--out", str(out), "--workers", "1"]
    assert main([*args, *given]) == 0
    printed = capsys.readouterr().out.splitlines()
    assert "  overrides of the base: --set checks.surface_from_s=1.0 --duration 3.5" in printed
    table = pq.read_table(out / RESULTS_NAME).to_pydict()
    assert table["t_end_s"] == [3.5] * 4
    summary = json.loads((out / SUMMARY_NAME).read_text(encoding="utf-8"))
    assert summary["sweep"]["overrides"] == {
        "checks": {"surface_from_s": 1.0},
        "run": {"duration_s": 3.5},
    }
    # Both paper checks of the base look past 3.5 s: left out, as an `extends` leaves them.
    geoms = ("floor", "wall_south", "wall_north", "wall_west", "wall_east")
    expected = [*(f"clearance.basin_{g}" for g in geoms), "clearance.water_surface"]
    assert [c["id"] for c in summary["checks"]] == expected
    # The worst run's file reproduces it alone, the base's overrides included.
    worst = summary["worst"][0]
    surface = worst["values"]["clearance.water_surface"]["value"]
    alone = tmp_path / "alone"
    worst_file = out / "worst" / f"mc_{worst['run']:05d}.toml"
    assert main(["run", str(worst_file), "--out", str(alone), "--no-rrd"]) == 0
    run = json.loads((alone / "summary.json").read_text(encoding="utf-8"))
    assert run["scenario"]["content"]["run"]["duration_s"] == 3.5
    by_geom = {c["geom"]: c["min_m"] for c in run["clearance"]["clearances"]}
    assert by_geom["water_surface"] == pytest.approx(surface, abs=1e-9)  # summary.json rounds
    # Without --set the sweep's summary has no overrides key.
    reference, _ = sweep_reference
    assert "overrides" not in json.loads((reference / SUMMARY_NAME).read_text())["sweep"]


def test_a_bad_override_of_the_base_exits_2_naming_it_and_writes_nothing(
    sweep_dir, tmp_path, capsys
):
    out = tmp_path / "bad"
    args = ["sweep", str(sweep_dir / "mc.toml"), "--out", str(out), "--workers", "1"]
    assert main([*args, "--set", "run.duration_s=[1]"]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1, err
    assert "short.toml: --set run.duration_s: Input should be a valid number" in err
    assert not out.exists()
