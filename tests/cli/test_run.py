"""`auvsim run` (sim/cli/run.py): the files it writes, determinism, the recording options
(`--rrd`, `--no-rrd`), the progress bar, and clean failures on bad input."""

from __future__ import annotations

import io
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from sim.cli import main
from sim.errors import InputError
from sim.outputs.files import read_trajectory
from sim.outputs.kinds import RRD_NAME
from sim.outputs.recording import read_recording
from tests.conftest import SCENARIOS, WANDERS, scenario_with

REQUIRED = "t,x,y,z,phi,theta,psi,u,v,w,p,q,r,n1,n2,n3,n4".split(",")


def run_cli(*args: str) -> int:
    return main(list(args))


def test_run_writes_trajectory_and_summary(tmp_path, capsys):
    out = tmp_path / "out"
    start = time.perf_counter()
    assert run_cli("run", str(SCENARIOS / "open_loop_cruise.toml"), "--out", str(out)) == 0
    elapsed = time.perf_counter() - start
    traj = read_trajectory(out / "trajectory.csv")
    assert list(traj)[: len(REQUIRED)] == REQUIRED
    assert traj["t"].size == 301  # 30 s at the 0.1 s control sample, both ends included
    np.testing.assert_allclose(np.diff(traj["t"]), 0.1, atol=1e-9)
    assert traj["u"][-1] == pytest.approx(1.0, rel=0.005)  # n u0 / n0 = 2.6 * 2 / 5.2
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "ok" and summary["partial"] is False
    assert summary["steps"] == 3000
    assert summary["final_state"]["u_mps"] == pytest.approx(traj["u"][-1], rel=1e-9)
    assert summary["final_state"]["psi_rad"] == pytest.approx(traj["psi"][-1], rel=1e-9)
    assert summary["parameters"]["values"]["rigid_body"]["m"] == 652.8
    assert summary["parameters"]["provenance"]["rigid_body.m"] == "Appendix B, m"
    assert summary["parameters"]["units"]["rigid_body.m"] == "kg"
    assert "timing" not in summary  # the wall time is printed, not written
    # The printed line says what the files hold; its wall time is the run's own, inside the
    # command's.
    line = capsys.readouterr().out.splitlines()[0]
    wall = float(line.split(" s wall")[0].rsplit(", ", 1)[1])
    assert 0.0 <= wall <= elapsed + 0.01
    assert line == (
        f"open_loop_cruise: ok, 301 rows, 3000 steps, {wall:.2f} s wall; final depth "
        f"{traj['z'][-1]:.3f} m, speed {traj['u'][-1]:.3f} m/s -> {out}"
    )


def test_runs_are_deterministic(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    scenario = str(SCENARIOS / "open_loop_manoeuvre.toml")
    assert run_cli("run", scenario, "--out", str(a)) == 0
    assert run_cli("run", scenario, "--out", str(b)) == 0
    assert (a / "trajectory.csv").read_bytes() == (b / "trajectory.csv").read_bytes()
    assert (a / "summary.json").read_bytes() == (b / "summary.json").read_bytes()


def _scenario(tmp_path, text: str):
    p = tmp_path / "bad.toml"
    p.write_text(text)
    return p


GOOD = (SCENARIOS / "open_loop_cruise.toml").read_text()


GOOD_PATH = str(SCENARIOS / "open_loop_cruise.toml")


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("name = \n", "malformed TOML"),
        (GOOD.replace("[run]\n", "[run]\nspeed = 3\n"), "run.speed: unknown key"),
        (GOOD.replace("duration_s = 30.0", "duration_s = nan"), "run.duration_s: must be a finite"),
        (
            GOOD.replace("[initial]\n", '[vehicle]\nmodel = "missing.xml"\n\n[initial]\n'),
            "missing.xml",
        ),
        (
            GOOD.replace("[initial]\n", '[vehicle]\ncoefficients = "nope.toml"\n\n[initial]\n'),
            "nope.toml",
        ),
        (
            GOOD.replace("n_rps = [2.6, 2.6, 2.6, 2.6]", "n_rps = [2.6, 2.6, 2.6]"),
            "open_loop.steps[0].n_rps",
        ),
        (GOOD.replace("dt_s = 0.01", "dt_s = 0.03"), "run: "),
        (GOOD.replace("z_m = 1.0", 'z_m = "deep"'), "initial.z_m"),
        (
            GOOD.replace("[initial]\n", "[vehicle.overrides.rigid_body]\nm = true\n\n[initial]\n"),
            "bad.toml: vehicle.overrides.rigid_body.m: Input should be a valid number, got True",
        ),
        (
            GOOD.replace(
                "[initial]\n", '[vehicle.overrides.rigid_body]\nm = "652.8"\n\n[initial]\n'
            ),
            "bad.toml: vehicle.overrides.rigid_body.m: Input should be a valid number",
        ),
        (
            # MuJoCo's compiler refused this mass, and the message blamed the MJCF.
            GOOD.replace(
                "[initial]\n", "[vehicle.overrides.rigid_body]\nm = 1e-300\n\n[initial]\n"
            ),
            "bad.toml: vehicle.overrides.rigid_body.m: must be within [0.001, 1e+08] kg",
        ),
        (
            GOOD.replace("duration_s = 30.0", "duration_s = 100000.0"),
            "bad.toml: run: duration_s / dt_s = 1e+07 physics steps is over the limit of "
            "1,000,000 (MAX_PHYSICS_STEPS",
        ),
        (
            GOOD.replace("[2.6, 2.6, 2.6, 2.6]", "[2.6, 9.0, 2.6, 2.6]"),
            "bad.toml: open_loop.steps[0].n_rps[1]: 9 rev/s is outside the propeller speed limits",
        ),
        (
            GOOD.replace("[initial]\n", "[tank]\nwidth_m = 1e12\n\n[initial]\n"),
            "bad.toml: tank.width_m: must be within [0, 1000] m (MAX_EXTENT_M",
        ),
        (
            "a = " + "[" * 3000 + "]" * 3000 + "\n",
            "bad.toml: tables and arrays nest deeper than 16",
        ),
        ("a = " + "[" * 17 + "]" * 17 + "\n", "bad.toml: tables and arrays nest deeper than 16"),
        ("# " + "x" * (1 << 20) + "\n", "bad.toml: is over 1048576 bytes, the largest scenario"),
        (
            # Found by tests/e2e/test_cli_fuzz.py: the roll bias's y_G made the inertia about the
            # centre of gravity break A + B >= C, and pydantic's error escaped as a traceback.
            GOOD.replace(
                "[initial]\n",
                "[vehicle]\nroll_bias_deg = 8.4\n[vehicle.overrides.rigid_body]\nI_x = 0.0078125"
                "\n\n[initial]\n",
            ),
            "bad.toml: vehicle.roll_bias_deg: y_G = 0.002953 m: rigid_body: the principal moments",
        ),
        (
            # Found by tests/e2e/test_cli_fuzz.py: a key holding a carriage return split the line.
            GOOD.replace("[initial]\n", '[initial]\n"a\\r" = 1\n'),
            "bad.toml: initial.a\\r: unknown key",
        ),
    ],
    ids=[
        "malformed",
        "unknown-key",
        "nan",
        "missing-model",
        "missing-coefficients",
        "wrong-length",
        "off-grid",
        "wrong-type",
        "bool-mass",
        "string-mass",
        "tiny-mass",
        "too-many-steps",
        "propeller-speed-above-n_max",
        "huge-basin",
        "nested-3000",
        "nested-17",
        "huge-file",
        "roll-bias-without-a-rigid-body",
        "carriage-return-in-a-key",
    ],
)
def test_bad_input_exits_2_naming_the_key_and_writes_nothing(tmp_path, capsys, text, needle):
    path = _scenario(tmp_path, text)
    out = tmp_path / "out"
    assert run_cli("run", str(path), "--out", str(out)) == 2
    err = capsys.readouterr().err.strip()
    assert needle in err
    assert len(err.splitlines()) == 1
    assert not out.exists()
    assert [p.name for p in tmp_path.iterdir()] == ["bad.toml"]


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (
            lambda d: ["run", GOOD_PATH, "--out", str(d / "file")],
            "file: --out: exists and is not a",
        ),
        (
            lambda d: ["run", GOOD_PATH, "--out", str(d / "file" / "sub")],
            "sub: --out: cannot be created: ",
        ),
        (
            lambda d: ["run", GOOD_PATH, "--rrd", str(d / "dir.rrd")],
            "dir.rrd: --rrd: exists and is not a file",
        ),
        (
            lambda d: ["check", GOOD_PATH, "--json", str(d / "dir.rrd")],
            "--json: exists and is not a file",
        ),
        (lambda d: ["check", GOOD_PATH, "--json", "/dev/null"], "--json: exists and is not a file"),
    ],
    ids=["out-is-a-file", "out-under-a-file", "rrd-is-a-directory", "json-dir", "json-device"],
)
def test_an_unwritable_output_is_refused_before_the_run(tmp_path, capsys, args, needle):
    (tmp_path / "file").write_text("x")
    (tmp_path / "dir.rrd").mkdir()
    before = sorted(p.name for p in tmp_path.iterdir())
    assert run_cli(*args(tmp_path)) == 2
    captured = capsys.readouterr()
    assert needle in captured.err and len(captured.err.strip().splitlines()) == 1
    assert captured.out == ""  # refused before the run: no report was printed
    assert sorted(p.name for p in tmp_path.iterdir()) == before
    assert [p.name for p in (tmp_path / "dir.rrd").iterdir()] == []


def test_missing_scenario_file(tmp_path, capsys):
    assert run_cli("run", str(tmp_path / "none.toml"), "--out", str(tmp_path / "o")) == 2
    assert "none.toml: scenario file not found" in capsys.readouterr().err


def test_diverging_run_keeps_a_partial_log(tmp_path, capsys):
    # With the low-speed guard almost removed, eq. (10)'s 1/u makes the start explode.
    text = GOOD.replace(
        "[initial]\n", "[vehicle.overrides.thrust]\nu_low = 1e-9\n\n[initial]\n"
    ).replace("n_rps = [2.6, 2.6, 2.6, 2.6]", "n_rps = [5.2, 5.2, 5.2, 5.2]")
    out = tmp_path / "out"
    assert run_cli("run", str(_scenario(tmp_path, text)), "--out", str(out)) == 3
    assert "diverged" in capsys.readouterr().err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["partial"] is True and summary["status"] == "diverged"
    traj = read_trajectory(out / "trajectory.csv")
    assert 1 <= traj["t"].size < 301
    assert np.all(np.isfinite(traj["u"]))


TANK_TEST = SCENARIOS / "tank_test.toml"


MANOEUVRE = SCENARIOS / "open_loop_manoeuvre.toml"


def test_bad_current_input_exits_2(tmp_path, capsys):
    text = (
        MANOEUVRE.read_text(encoding="utf-8")
        + "\n[current]\nspeed_mps = -1.0\ndirection_deg = 0.0\n"
    )
    path = tmp_path / "bad.toml"
    path.write_text(text, encoding="utf-8")
    assert main(["run", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert "current.speed_mps" in err and len(err.splitlines()) == 1
    with pytest.raises(InputError, match=r"controller\.speed_reference"):
        scenario_with(TANK_TEST, controller={"speed_reference": "air"})


# --- auvsim run: --rrd, --no-rrd, progress -------------------------------------------------------
def test_run_rrd_option_writes_there_and_not_in_the_run_dir(tmp_path, capsys):
    out, rrd = tmp_path / "run", tmp_path / "elsewhere" / "cruise.rrd"
    code = main(
        ["run", str(SCENARIOS / "open_loop_cruise.toml"), "--out", str(out), "--rrd", str(rrd)]
    )
    assert code == 0
    assert f"recording: {rrd}" in capsys.readouterr().out
    assert sorted(p.name for p in out.iterdir()) == ["summary.json", "trajectory.csv"]
    assert len(read_recording(rrd)["/series/depth/z"].rows("Scalars:scalars")) == 301
    assert not [p for p in rrd.parent.iterdir() if p.name != "cruise.rrd"]  # no temp file left


def test_a_diverged_run_is_recorded_up_to_where_it_stopped(tmp_path, capsys):
    # As in test_diverging_run_keeps_a_partial_log: without the low-speed guard, eq. (10)'s
    # 1/u makes the start explode.
    text = (
        (SCENARIOS / "open_loop_cruise.toml")
        .read_text()
        .replace("[initial]\n", "[vehicle.overrides.thrust]\nu_low = 1e-9\n\n[initial]\n")
        .replace("n_rps = [2.6, 2.6, 2.6, 2.6]", "n_rps = [5.2, 5.2, 5.2, 5.2]")
    )
    scenario = tmp_path / "diverging.toml"
    scenario.write_text(text)
    out = tmp_path / "run"
    assert main(["run", str(scenario), "--out", str(out)]) == 3
    traj = read_trajectory(out / "trajectory.csv")
    rec = read_recording(out / RRD_NAME)
    assert 1 <= traj["t"].size < 301
    assert len(rec["/series/depth/z"].rows("Scalars:scalars")) == traj["t"].size
    assert rec["/__properties/scenario"].static["status"] == [["diverged"]]


def test_no_rrd_writes_no_recording(tmp_path):
    out = tmp_path / "run"
    assert (
        main(["run", str(SCENARIOS / "open_loop_cruise.toml"), "--out", str(out), "--no-rrd"]) == 0
    )
    assert sorted(p.name for p in out.iterdir()) == ["summary.json", "trajectory.csv"]


@pytest.mark.parametrize(
    ("extra", "needle"),
    [
        (["--rrd", "{tmp}/run.txt"], "--rrd: must end in .rrd"),
        (["--rrd", "{tmp}/a.rrd", "--no-rrd"], "not allowed with argument"),
    ],
    ids=["not-rrd", "both"],
)
def test_bad_rrd_option_exits_2_and_writes_nothing(tmp_path, capsys, extra, needle):
    out = tmp_path / "run"
    args = [a.replace("{tmp}", str(tmp_path)) for a in extra]
    try:
        code = main(["run", str(SCENARIOS / "open_loop_cruise.toml"), "--out", str(out), *args])
    except SystemExit as exc:  # argparse's usage errors exit with 2 themselves
        code = exc.code
    assert code == 2
    assert needle in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_progress_bar_is_silent_off_a_terminal(monkeypatch):
    from sim.cli.run import _progress_printer

    monkeypatch.setattr(sys, "stderr", io.StringIO())
    assert _progress_printer() is None

    class Tty(io.StringIO):
        def isatty(self) -> bool:
            return True

    tty = Tty()
    monkeypatch.setattr(sys, "stderr", tty)
    show = _progress_printer()
    assert show is not None
    show(22.5, 45.0)
    show(45.0, 45.0)
    lines = tty.getvalue().split("\r")[1:]
    assert lines[0] == "[" + "#" * 15 + " " * 15 + "]   22.5 / 45.0 s"
    assert lines[1] == "[" + "#" * 30 + "]   45.0 / 45.0 s\n"


def test_a_relative_out_is_where_it_was_checked_whatever_the_controller_does(
    tmp_path, monkeypatch, capsys
):
    """`--out` and `--rrd` are fixed before any user code runs: a factory's os.chdir does not
    move the outputs away from the folder that was checked."""
    (tmp_path / "wander.py").write_text(WANDERS, encoding="utf-8")
    (tmp_path / "s.toml").write_text(
        f'extends = "{SCENARIOS / "tank_test.toml"}"\nname = "wander"\npaper_checks = []\n'
        '[controller]\ntype = "python"\nentry = "wander.py:make"\n[run]\nduration_s = 1.0\n',
        encoding="utf-8",
    )
    monkeypatch.chdir(tmp_path)
    assert run_cli("run", "s.toml", "--out", "runs/w", "--rrd", "w.rrd") == 0
    assert (tmp_path / "runs" / "w" / "trajectory.csv").is_file()
    assert (tmp_path / "w.rrd").is_file()
    assert not (tmp_path / "elsewhere" / "runs").exists()
    assert not (tmp_path / "elsewhere" / "w.rrd").exists()
    assert "-> runs/w" in capsys.readouterr().out  # shown as given
    monkeypatch.chdir(tmp_path)  # the factory moved us again
    assert run_cli("run", "s.toml", "--no-rrd") == 0  # the default out/<name> too
    assert (tmp_path / "out" / "wander" / "summary.json").is_file()


# A controller that says it is running, then waits inside its call for the signal.
WAITS = """
import time
import numpy as np

def make(spec):
    def controller(m, c):
        if m.t[0] >= 0.5:
            print("in the controller", flush=True)
            time.sleep(120)
        return np.full((spec.n_vehicles, 4), 3.0)
    return controller
"""


@pytest.mark.parametrize(("signum", "code"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_real_signal_inside_a_controller_interrupts_the_run(tmp_path, signum, code):
    """The guard that turns what a controller raises into its failure lets a real Ctrl-C or
    SIGTERM through: exit 130 or 143, "interrupted", nothing written; not a failed run."""
    (tmp_path / "waits.py").write_text(WAITS, encoding="utf-8")
    scenario = tmp_path / "s.toml"
    scenario.write_text(
        f'extends = "{SCENARIOS / "tank_test.toml"}"\nname = "waits"\npaper_checks = []\n'
        '[controller]\ntype = "python"\nentry = "waits.py:make"\n[run]\nduration_s = 1.0\n',
        encoding="utf-8",
    )
    out = tmp_path / "out"
    proc = subprocess.Popen(
        [sys.executable, "-m", "sim.cli", "run", str(scenario), "--out", str(out), "--no-rrd"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        # Whatever the parent ignores, the child gets the default disposition of SIGINT.
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
        start_new_session=True,
    )
    try:
        assert proc.stdout.readline().strip() == "in the controller"
        proc.send_signal(signum)
        assert proc.wait(timeout=60) == code
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    err = proc.stderr.read()
    assert ("terminated" if signum == signal.SIGTERM else "interrupted") in err, err
    assert "failed" not in err and not out.exists()


# --- quick variants: --set KEY=VALUE and --duration S -----------------------------------------
CRUISE = str(SCENARIOS / "open_loop_cruise.toml")


def test_duration_cuts_the_run_and_the_summary_records_it(tmp_path, capsys):
    full, short = tmp_path / "full", tmp_path / "short"
    assert run_cli("run", CRUISE, "--out", str(full), "--no-rrd") == 0
    assert run_cli("run", CRUISE, "--out", str(short), "--no-rrd", "--duration", "5") == 0
    traj = read_trajectory(short / "trajectory.csv")
    assert traj["t"][-1] == 5.0 and traj["t"].size == 51
    # The first 5 s of the 30 s run, to the byte: only the end moved.
    full_lines = (full / "trajectory.csv").read_text().splitlines()
    assert (short / "trajectory.csv").read_text().splitlines() == full_lines[:52]
    summary = json.loads((short / "summary.json").read_text())
    assert summary["overrides"] == {"run": {"duration_s": 5}}
    assert summary["parameters"]["run"]["duration_s"] == 5.0
    assert summary["steps"] == 500
    # Without overrides the summary has no such key (its bytes are as before).
    assert "overrides" not in json.loads((full / "summary.json").read_text())
    assert "  overrides: --duration 5" in capsys.readouterr().out.splitlines()


def test_duration_leaves_out_what_falls_after_the_end_as_extends_does(tmp_path, capsys):
    out = tmp_path / "o"
    scenario = str(SCENARIOS / "tank_test.toml")
    assert run_cli("run", scenario, "--out", str(out), "--no-rrd", "--duration", "3") == 0
    printed = capsys.readouterr().out.splitlines()
    left = [line for line in printed if line.startswith("  left out: ")]
    summary = json.loads((out / "summary.json").read_text())
    # The heading step at 20 s, the surface margin from 10 s and the 8 paper checks.
    assert len(left) == 10 and len(summary["scenario"]["left_out"]) == 10
    assert "commands[1] (from tank_test.toml) at t = 20 s: after the run's end" in left[0]
    assert "paper_checks" not in summary


def test_duration_leaves_out_statements_past_the_end_under_their_own_name(tmp_path, capsys):
    """A scenario's [[statements]] (the paper checks' other name) past a shortened run's end
    are left out as its paper checks are: by --duration and by a variant that extends it
    (both were an error, "statements[0]: refers to a time after the run ends")."""
    scenario = SCENARIOS / "remus100_autopilot.toml"
    out = tmp_path / "o"
    assert run_cli("run", str(scenario), "--out", str(out), "--no-rrd", "--duration", "4") == 0
    left = [ln for ln in capsys.readouterr().out.splitlines() if ln.startswith("  left out: ")]
    assert [ln.split("'")[1] for ln in left] == ["heading_held", "depth_reached"]
    assert all(ln.startswith("  left out: statement '") for ln in left), left
    assert read_trajectory(out / "trajectory.csv")["t"][-1] == 4.0
    variant = tmp_path / "short.toml"
    variant.write_text(
        f'extends = "{scenario.as_posix()}"\nname = "short"\n[run]\nduration_s = 4.0\n'
    )
    by_file = tmp_path / "f"
    assert run_cli("run", str(variant), "--out", str(by_file), "--no-rrd") == 0
    assert (by_file / "trajectory.csv").read_bytes() == (out / "trajectory.csv").read_bytes()


def test_set_changes_the_run_exactly_as_a_file_with_that_value(tmp_path):
    variant = tmp_path / "variant.toml"
    variant.write_text(
        f'extends = "{SCENARIOS / "tank_test.toml"}"\nname = "tank_test"\n'
        "[controller.R]\nuT = 2.0\n[run]\nduration_s = 3.0\n"
    )
    by_file, by_set, plain = tmp_path / "file", tmp_path / "set", tmp_path / "plain"
    scenario = str(SCENARIOS / "tank_test.toml")
    assert run_cli("run", str(variant), "--out", str(by_file), "--no-rrd") == 0
    args = ("--no-rrd", "--duration", "3")
    assert (
        run_cli("run", scenario, "--out", str(by_set), *args, "--set", "controller.R.uT=2.0") == 0
    )
    assert run_cli("run", scenario, "--out", str(plain), *args) == 0
    csv = (by_set / "trajectory.csv").read_bytes()
    assert csv == (by_file / "trajectory.csv").read_bytes()
    # ... and the weight matters: twice the cost on the thrusters moves the propellers.
    a = read_trajectory(by_set / "trajectory.csv")
    b = read_trajectory(plain / "trajectory.csv")
    assert np.max(np.abs(a["n1"] - b["n1"])) > 0.01
    summary = json.loads((by_set / "summary.json").read_text())
    assert summary["overrides"] == {"controller": {"R": {"uT": 2.0}}, "run": {"duration_s": 3}}
    assert summary["scenario"]["content"]["controller"]["R"] == {"uT": 2.0}


@pytest.mark.parametrize(
    ("given", "needle"),
    [
        (["--set", "run.duration_s=abc"], "--set run.duration_s: Input should be a valid number"),
        (["--set", "run.duration_sec=5"], "--set run.duration_sec: unknown key"),
        (["--set", "run.duration_s=-1"], "--set run.duration_s: "),
        (["--set", "run.duration_s"], "--set: 'run.duration_s': expected KEY=VALUE"),
        (["--set", "initial.n_rps=[1.0,"], "--set initial.n_rps: '[1.0,' is not a TOML value"),
        (["--set", "name=true"], "--set name: Input should be a valid string"),
        (["--set", "run..x=1"], "--set run..x: a key is names"),
        (
            ["--duration", "5", "--set", "run.duration_s=4"],
            "--duration: given twice (also by --set run.duration_s)",
        ),
        (["--set", "run=1", "--set", "run.seed=2"], "--set run.seed: run is given a value"),
        (["--duration", "soon"], "--duration: Input should be a valid number"),
    ],
)
def test_bad_overrides_exit_2_naming_the_option_and_write_nothing(tmp_path, capsys, given, needle):
    out = tmp_path / "out"
    assert run_cli("run", CRUISE, "--out", str(out), *given) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and needle in err, err
    assert not out.exists()


def test_set_values_are_toml_and_a_bare_word_is_a_string(tmp_path):
    out = tmp_path / "o"
    given = ["--set", "name=quick_cruise", "--set", 'description="a b"', "--set", "run.seed=7"]
    assert run_cli("run", CRUISE, "--out", str(out), "--no-rrd", *given, "--duration", "1.5") == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["scenario"]["name"] == "quick_cruise"
    assert summary["overrides"] == {
        "name": "quick_cruise",
        "description": "a b",
        "run": {"seed": 7, "duration_s": 1.5},
    }
    assert read_trajectory(out / "trajectory.csv")["t"][-1] == 1.5


def test_a_navigating_run_prints_its_navigation_line(tmp_path, capsys):
    """Issue 28: the printout has the navigation's largest error with its time, its RMS and
    the fixes used and rejected (sim/outputs/printout.py), as summary.json records them."""
    out = tmp_path / "nav"
    assert main(["run", str(SCENARIOS / "tank_nav.toml"), "--out", str(out), "--no-rrd",
                 "--duration", "5"]) == 0  # fmt: skip
    lines = [ln for ln in capsys.readouterr().out.splitlines() if "navigation (" in ln]
    assert len(lines) == 1
    nav = json.loads((out / "summary.json").read_text())["navigation"]
    assert (
        f"largest error {nav['error']['max_m']:.3f} m at t = {nav['error']['t_s']:g} s" in lines[0]
    )
    assert "fixes used" in lines[0] and "rejected" in lines[0]
