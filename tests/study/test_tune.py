"""The Q/R tuner (sim/study/tune.py), run as `auvsim tune`: from weights that fail the tank
test (R x 100), differential evolution over log10 R and log10 Q_Z finds weights that pass
every check within 12 simulations (two generations of six), and writes them as a weights file
that a scenario can use.

The tank test is shortened to 27 s with the statements that end by then (depth and heading
hold over 15-20 s, speed at 20 s, all four saturated within 20-27 s, the speed dip over
20-27 s instead of 20-30 s): R x 100 fails the depth hold (0.37 m against 0.05 m) and the
speed at 20 s (0.36 m/s against 0.05 m/s).

The PID's gains and the REMUS 100's depth-and-heading autopilot's are searched the same way;
the autopilot's on 20 s cuts of scenarios/remus100_autopilot.toml (a 5 m depth step), each
run a batch of its own, its file a tuning file for `[controller] tuning`."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from controllers.config import load_lq_config
from controllers.depth_heading import load_depth_heading_gains
from controllers.pid import load_pid_gains
from sim.cli import main
from sim.errors import InputError, shown_path
from sim.run.runner import run_scenario
from sim.run.scenario import load_scenario, with_overrides
from sim.study.executors import InProcess
from sim.study.tune import (
    DEPTH_HEADING_GAINS,
    DEPTH_HEADING_NAMES,
    FAILED_MARGIN,
    PID_NAMES,
    smallest_margin,
    tune,
)
from tests.conftest import SCENARIOS, TUNE_CHECKS, scenario_with, short_tank_test, tune_scenario


def test_tune_finds_passing_weights_from_failing_ones(tmp_path, capsys):
    out = tmp_path / "tuned"
    args = ["tune", str(tune_scenario(tmp_path)), "--budget", "12", "--population", "6"]
    args += ["--weights", "R.uT,Q.Z", "--decades", "3", "--workers", "1", "--out", str(out)]
    assert main(args) == 0, capsys.readouterr()
    report = json.loads((out / "tune.json").read_text())
    assert report["start_margin"] < 0  # R x 100 fails
    assert report["start"] == {"R.uT": 100.0, "Q.Z": 2000.0}
    assert report["evaluations"] <= 12
    assert report["passed"] and report["best_margin"] >= 0
    # The checks were measured on a run that read the written file; all pass.
    assert {c["id"] for c in report["checks"]} == {c[0] for c in TUNE_CHECKS}
    assert all(c["pass"] for c in report["checks"])
    assert min(c["margin"] for c in report["checks"]) == pytest.approx(report["best_margin"])
    # The file is a weights file ready to use, holding the weights found.
    loaded = load_lq_config(out / "weights.toml").config
    assert loaded.R.uT == report["best"]["R.uT"] and loaded.Q.Z == report["best"]["Q.Z"]
    assert loaded.Q.psi == 3000.0  # not searched: as the scenario had it
    assert 1e-1 <= loaded.R.uT <= 1e5  # within 3 decades of 100
    assert (out / "convergence.png").stat().st_size > 1000
    assert len(report["history"]) == 2
    assert report["history"][-1]["best"] == report["best_margin"]


# --- the pieces of the search -----------------------------------------------------------------
SHORT_CHECKS = [
    {
        "id": "depth",
        "statement": "d",
        "kind": "max_error",
        "signal": "depth",
        "window_s": [1.0, 3.0],
        "limit": 0.5,
    },
    {
        "id": "speed",
        "statement": "s",
        "kind": "error_at",
        "signal": "speed",
        "t_s": 3.0,
        "limit": 0.9,
    },
]


def test_the_score_is_the_smallest_margin_and_a_failed_run_the_worst():
    sc = short_tank_test(3.0, paper_checks=SHORT_CHECKS)
    ok = {"status": "ok", "check.depth.margin": 0.4, "check.speed.margin": -0.2}
    assert smallest_margin(sc, ok) == -0.2
    assert smallest_margin(sc, {**ok, "status": "diverged"}) == FAILED_MARGIN
    assert smallest_margin(sc, {**ok, "check.depth.margin": math.nan}) == FAILED_MARGIN
    assert smallest_margin(sc, {**ok, "check.speed.margin": -1e9}) == FAILED_MARGIN  # floored


def test_the_search_refuses_what_it_cannot_search(tmp_path):
    sc = short_tank_test(3.0, paper_checks=SHORT_CHECKS)
    ex = InProcess()
    with pytest.raises(InputError, match=r"--decades: must be in \(0, 20\]"):
        tune(sc, executor=ex, budget=12, decades=25.0)
    with pytest.raises(InputError, match=r"--target-margin: must be a finite number"):
        tune(sc, executor=ex, budget=12, target_margin=math.nan)
    with pytest.raises(InputError, match=r"--weights: names no weight"):
        tune(sc, executor=ex, budget=12, weights=[])
    zero_q = short_tank_test(
        3.0, paper_checks=SHORT_CHECKS, controller={"type": "lq", "Q": {"q": 0.0}}
    )
    with pytest.raises(InputError, match=r"controller\.Q\.q: is 0: a search in log space") as info:
        tune(zero_q, executor=ex, budget=12, weights=["Q.q"])
    assert info.value.file == shown_path(zero_q.path)
    open_loop = scenario_with(
        SCENARIOS / "open_loop_cruise.toml", paper_checks=SHORT_CHECKS[:1], run={"duration_s": 3.0}
    )
    with pytest.raises(InputError, match=r"controller: tune needs the LQ \[controller\]"):
        tune(open_loop, executor=ex, budget=12)


def test_a_short_search_reports_each_generation_and_verifies_its_best():
    """Two generations of five over R.uT alone: the history has one entry per generation, the
    best is within the bounds, and the checks reported are those of a run with the best weights."""
    sc = short_tank_test(3.0, paper_checks=SHORT_CHECKS)
    seen = []
    result = tune(
        sc,
        executor=InProcess(),
        budget=10,
        weights=["R.uT"],
        population=5,
        decades=1.0,
        progress=seen.append,
    )
    assert [h["generation"] for h in result.history] == [0, 1] and seen == result.history
    assert result.evaluations == 10 and result.names == ("R.uT",)
    lo, hi = result.bounds["R.uT"]
    assert (lo, hi) == pytest.approx((0.1, 10.0))
    assert lo <= result.best["R.uT"] <= hi
    assert result.history[-1]["best"] == result.best_margin >= result.start_margin
    verified = run_scenario(with_overrides(sc, {"controller": result.weights()}))
    assert [c["measured"] for c in result.checks] == [c["measured"] for c in verified.paper_checks]
    assert result.weights()["R"]["uT"] == result.best["R.uT"]
    assert result.weights()["Q"]["psi"] == result.start["Q.psi"]


# --- the PID's gains ---------------------------------------------------------------------------
PID_CHECKS = TUNE_CHECKS[:3]  # depth and heading hold over 15-20 s, the speed at 20 s


def _pid_scenario(folder: Path) -> Path:
    """The tank test's first 20 s under the PID with a heading gain of 5 rev/s per rad (the
    shipped gain / 5): it fails the heading hold."""
    text = f'extends = "{SCENARIOS / "tank_test_pid.toml"}"\nname = "tank_tune_pid_20s"\n'
    text += "[controller.heading]\nkp = 5.0\n[run]\nduration_s = 20.0\n"
    text += "[[commands]]\nt_s = 0.0\nspeed_mps = 1.0\ndepth_m = 0.5\nheading_deg = 60.0\n"
    for cid, kind, signal, rest in PID_CHECKS:
        text += f'\n[[paper_checks]]\nid = "{cid}"\nstatement = "{cid}"\nkind = "{kind}"\n'
        text += f'signal = "{signal}"\n' + rest + "\n"
    path = folder / "tune_pid.toml"
    path.write_text(text, encoding="utf-8")
    return path


def test_tune_searches_the_pids_gains_and_writes_a_gains_file(tmp_path, capsys):
    out = tmp_path / "tuned"
    args = ["tune", str(_pid_scenario(tmp_path)), "--budget", "12", "--population", "6"]
    args += ["--weights", "heading.kp", "--decades", "1", "--workers", "1", "--out", str(out)]
    assert main(args) == 0, capsys.readouterr()
    report = json.loads((out / "tune.json").read_text())
    assert report["start"] == {"heading.kp": 5.0} and report["start_margin"] < 0
    assert report["passed"] and report["best_margin"] >= 0
    assert report["bounds"]["heading.kp"] == pytest.approx([0.5, 50.0])
    assert report["gains_file"] == str(out / "gains.toml") and "weights_file" not in report
    assert sorted(p.name for p in out.iterdir()) == ["convergence.png", "gains.toml", "tune.json"]
    # The file is a gains file ready to use: the gain found, the others as the scenario had them.
    loaded = load_pid_gains(out / "gains.toml")
    shipped = load_pid_gains(SCENARIOS.parent / "models" / "dusauv" / "dusauv_pid.toml").config
    assert loaded.config.heading.kp == report["best"]["heading.kp"]
    assert loaded.config.heading.ki == shipped.heading.ki
    assert loaded.config.depth == shipped.depth and loaded.config.speed == shipped.speed
    assert loaded.provenance["heading.kp"].startswith("auvsim tune on ")
    assert loaded.provenance["pitch.kp"].startswith("not tuned: as in ")
    # A scenario that names the file measures what tune.json reports.
    text = (tmp_path / "tune_pid.toml").read_text().replace("kp = 5.0\n", "")
    text = text.replace("[controller.heading]\n", f'[controller]\ngains = "{out / "gains.toml"}"\n')
    (tmp_path / "uses.toml").write_text(text)
    result = run_scenario(load_scenario(tmp_path / "uses.toml"))
    assert [c["measured"] for c in result.paper_checks] == [c["measured"] for c in report["checks"]]


def test_a_pid_search_refuses_what_it_cannot_search():
    ex = InProcess()
    pid = short_tank_test(3.0, paper_checks=SHORT_CHECKS, controller={"type": "pid"})
    with pytest.raises(InputError, match=r"--weights: unknown gain 'Q\.u' \(known: speed\.kp,"):
        tune(pid, executor=ex, budget=12, weights=["Q.u"])
    zero = short_tank_test(
        3.0, paper_checks=SHORT_CHECKS, controller={"type": "pid", "heading": {"ki": 0.0}}
    )
    with pytest.raises(InputError, match=r"controller\.heading\.ki: is 0: a search in log space"):
        tune(zero, executor=ex, budget=12, weights=["heading.ki"])
    python = short_tank_test(
        3.0, paper_checks=SHORT_CHECKS, controller={"type": "python", "entry": "a.py:f"}
    )
    # A Python controller is searched within its [tune.params]: without them, nothing to search.
    with pytest.raises(InputError, match=r"tune\.params: missing: tuning a type = \"python\""):
        tune(python, executor=ex, budget=12)


def test_a_pid_with_every_gain_zero_has_nothing_to_search():
    """No gain > 0 and no --weights: an InputError naming the scenario and controller.gains,
    not the optimiser's ValueError about an empty search space."""
    zeros = {"speed": {"kp": 0.0, "ki": 0.0}, "depth": {"kp": 0.0, "ki": 0.0}}
    zeros |= {"pitch": {"kp": 0.0, "kd": 0.0}, "heading": {"kp": 0.0, "ki": 0.0, "kd": 0.0}}
    sc = short_tank_test(3.0, paper_checks=SHORT_CHECKS, controller={"type": "pid", **zeros})
    with pytest.raises(InputError, match=r"controller\.gains: nothing to search") as info:
        tune(sc, executor=InProcess(), budget=12)
    assert info.value.file == shown_path(sc.path)
    assert "every gain (speed.kp, speed.ki, depth.kp," in str(info.value)


def test_the_pids_default_search_is_every_nonzero_gain():
    """Without --weights: the nine gains (not the pitch limit), minus a gain set to 0."""
    sc = short_tank_test(
        3.0, paper_checks=SHORT_CHECKS, controller={"type": "pid", "depth": {"ki": 0.0}}
    )
    result = tune(sc, executor=InProcess(), budget=16, population=16, decades=0.5)
    assert "depth.pitch_limit" in PID_NAMES and "depth.pitch_limit" not in result.names
    assert result.names == (
        "speed.kp",
        "speed.ki",
        "depth.kp",
        "pitch.kp",
        "pitch.kd",
        "heading.kp",
        "heading.ki",
        "heading.kd",
    )
    assert result.controller == "pid" and set(result.weights()) == {
        "speed",
        "depth",
        "pitch",
        "heading",
    }
    assert result.weights()["depth"] == {
        "kp": result.best["depth.kp"],
        "ki": 0.0,
        "pitch_limit": result.start["depth.pitch_limit"],
    }


# --- the REMUS 100's depth-and-heading autopilot -----------------------------------------------
REMUS_TUNING = SCENARIOS.parent / "models" / "remus100" / "controllers.toml"


def _remus_short(folder: Path, gains: str, *, name: str = "remus_short", extra: str = "") -> Path:
    """scenarios/remus100_autopilot.toml cut to 20 s: a 5 m depth step behind a fast setpoint
    filter (wn_d_z = 1 rad/s, so that 5 m is reachable by 15 s), the depth held within 1 m
    over 15-20 s; `gains` the [controller.depth_heading] lines. Measured with Kp_z = 0.01:
    3.72 m (fails); with PVS's 0.1: 0.50 m (passes)."""
    text = f'extends = "{SCENARIOS / "remus100_autopilot.toml"}"\nname = "{name}"\n'
    text += extra
    text += f"[controller.depth_heading]\nwn_d_z = 1.0\n{gains}\n[run]\nduration_s = 20.0\n"
    text += "[[commands]]\nt_s = 0.0\ndepth_m = 5.0\nheading_deg = 50.0\nspeed_mps = 2.0\n"
    text += '[[statements]]\nid = "depth"\nstatement = "Over 15-20 s the depth is within 1 m"\n'
    text += 'kind = "max_error"\nsignal = "depth"\nwindow_s = [15.0, 20.0]\nlimit = 1.0\n'
    path = folder / f"{name}.toml"
    path.write_text(text, encoding="utf-8")
    return path


def test_tune_searches_the_autopilots_gains_and_writes_a_tuning_file(tmp_path, capsys):
    """From a depth loop 10x too slow (Kp_z = 0.01: 3.72 m against 1 m, margin -2.717), ten
    simulations over log10 Kp_z find a gain that passes (measured: Kp_z = 0.0727, 0.356 m,
    +0.644); the tuning file written holds it, and a scenario that names the file (without
    the overrides) measures what tune.json says."""
    out = tmp_path / "tuned"
    path = _remus_short(tmp_path, "Kp_z = 0.01")
    args = ["tune", str(path), "--budget", "10", "--population", "5", "--seed", "0"]
    args += ["--weights", "depth_heading.Kp_z", "--workers", "1", "--out", str(out)]
    code = main(args)
    printed = capsys.readouterr().out
    assert code == 0, printed
    report = json.loads((out / "tune.json").read_text())
    assert report["start"] == {"depth_heading.Kp_z": 0.01}
    assert report["start_margin"] == pytest.approx(-2.7167, abs=1e-3)  # 3.7167 m against 1 m
    assert report["passed"] and report["best_margin"] >= 0
    assert report["bounds"]["depth_heading.Kp_z"] == pytest.approx([1e-4, 1.0])
    assert report["tuning_file"] == str(out / "gains.toml") and "gains_file" not in report
    assert sorted(p.name for p in out.iterdir()) == ["convergence.png", "gains.toml", "tune.json"]
    assert "tuning depth_heading.Kp_z" in printed and f"-> {out / 'gains.toml'}" in printed
    # The file: the gain found, the scenario's own override, the rest as shipped.
    loaded = load_depth_heading_gains(out / "gains.toml")
    shipped = load_depth_heading_gains(REMUS_TUNING)
    best = report["best"]["depth_heading.Kp_z"]
    assert loaded.Kp_z == best and 0.03 < best < 1.0
    assert loaded.wn_d_z == 1.0 and shipped.wn_d_z == 0.02
    assert loaded.lam == shipped.lam and loaded.actuators == shipped.actuators
    assert loaded.provenance["depth_heading.Kp_z"].startswith(
        f"tuned by `auvsim tune {shown_path(path)} --budget 10 --population 5 --decades 2 "
        "--seed 0 --weights depth_heading.Kp_z`"
    )
    assert loaded.provenance["depth_heading.lam"] == shipped.provenance["depth_heading.lam"]
    # A scenario that names the file, without [controller.depth_heading]: the same checks.
    uses = tmp_path / "uses.toml"
    text = path.read_text().replace("wn_d_z = 1.0\nKp_z = 0.01\n", "")
    text = text.replace("[controller.depth_heading]\n", "")
    text = text.replace('name = "remus_short"\n', 'name = "uses"\n')
    uses.write_text(text + f'[controller]\ntuning = "{out / "gains.toml"}"\n')
    sc = load_scenario(uses)
    assert sc.controller.depth_heading == {}
    result = run_scenario(sc)
    assert [c["measured"] for c in result.paper_checks] == [c["measured"] for c in report["checks"]]
    assert (1.0 - result.paper_checks[0]["measured"]) / 1.0 == pytest.approx(
        report["best_margin"], rel=1e-12
    )


def test_an_autopilot_search_refuses_what_it_cannot_search(tmp_path):
    """Bad input before any simulation: an unknown gain (the propeller's command is not one),
    a gain of 0 named where it was given (the scenario's override, or the tuning file)."""
    ex = InProcess()
    sc = load_scenario(_remus_short(tmp_path, ""))
    with pytest.raises(InputError, match=r"--weights: unknown gain 'depth_heading\.Kp' \(known: "):
        tune(sc, executor=ex, budget=10, weights=["depth_heading.Kp"])
    with pytest.raises(InputError, match=r"unknown gain 'depth_heading\.propeller_rps'"):
        tune(sc, executor=ex, budget=10, weights=["depth_heading.propeller_rps"])
    zero = load_scenario(_remus_short(tmp_path, "K_d = 0.0", name="zero"))
    with pytest.raises(
        InputError,
        match=r"controller\.depth_heading\.K_d: is 0: a search in log space needs a gain",
    ) as info:
        tune(zero, executor=ex, budget=10, weights=["depth_heading.K_d"])
    assert info.value.file == shown_path(zero.path)
    # the same 0 in a tuning file the scenario names: the file and its key
    text = REMUS_TUNING.read_text().replace("K_sigma = { value = 0.05,", "K_sigma = { value = 0.0,")
    (tmp_path / "tuning.toml").write_text(text)
    named = load_scenario(
        _remus_short(tmp_path, "", name="named", extra='[controller]\ntuning = "tuning.toml"\n')
    )
    with pytest.raises(InputError, match=r"depth_heading\.K_sigma: is 0") as info:
        tune(named, executor=ex, budget=10, weights=["depth_heading.K_sigma"])
    assert info.value.file == shown_path(tmp_path / "tuning.toml")
    assert info.value.key == "depth_heading.K_sigma"


def test_the_autopilots_default_search_is_its_loops_nonzero_gains(tmp_path):
    """Without --weights: the depth loop's five gains and the heading law's three, less a
    gain set to 0; the reference models' and Nomoto's numbers stay as they are."""
    sc = load_scenario(_remus_short(tmp_path, "K_w = 0.0"))
    sc = with_overrides(sc, {"run": {"duration_s": 1.0}, "statements": [_ONE_SECOND]})
    result = tune(sc, executor=InProcess(), budget=14, population=14, decades=0.5)
    assert DEPTH_HEADING_GAINS == tuple(
        f"depth_heading.{k}"
        for k in ("Kp_z", "Kp_theta", "Kd_theta", "Ki_theta", "K_w", "lam", "K_d", "K_sigma")
    )
    assert result.names == tuple(n for n in DEPTH_HEADING_GAINS if n != "depth_heading.K_w")
    assert "depth_heading.wn_d" in DEPTH_HEADING_NAMES and "depth_heading.wn_d" not in result.names
    assert result.controller == "depth_heading" and result.evaluations == 14
    table = result.weights()["depth_heading"]
    assert set(table) == {n.split(".")[1] for n in DEPTH_HEADING_NAMES}
    assert table["K_w"] == 0.0 and table["wn_d_z"] == 1.0  # not searched: the scenario's
    assert table["Kp_z"] == result.best["depth_heading.Kp_z"]
    for n in result.names:
        lo, hi = result.bounds[n]
        assert lo == pytest.approx(result.start[n] / 10**0.5) and lo <= result.best[n] <= hi


# A statement a 1 s run can be judged on: the depth within 1 m over its last half second.
_ONE_SECOND = {
    "id": "depth",
    "statement": "d",
    "kind": "max_error",
    "signal": "depth",
    "window_s": [0.5, 1.0],
    "limit": 1.0,
}


def test_the_autopilots_tune_starts_from_a_failing_depth_loop():
    """scenarios/remus100_tune.toml (Kp_z = 0.01, PVS's / 10) fails the depth statement by
    what the file and docs/sweeps.md say (3.887 m against 1 m), and holds the heading."""
    sc = load_scenario(SCENARIOS / "remus100_tune.toml")
    assert sc.controller.depth_heading == {"Kp_z": 0.01}
    by_id = {c["id"]: c for c in run_scenario(sc).paper_checks}
    depth, heading = by_id["depth_reached"], by_id["heading_held"]
    assert not depth["pass"] and depth["measured"] == pytest.approx(3.887, abs=5e-4)
    assert heading["pass"] and heading["measured"] == pytest.approx(0.360, abs=5e-4)
    quoted = f"{depth['measured']:.3f} m against 1 m over 170–200 s"
    assert quoted in " ".join((SCENARIOS.parent / "docs" / "sweeps.md").read_text().split())
    assert f"depth_reached {depth['measured']:.3f} m against its 1 m bound" in " ".join(
        (SCENARIOS / "remus100_tune.toml").read_text().replace("#", "").split()
    )


# --- a user's Python controller: its [controller.params] within its [tune.params] ------------
AUTOPILOT_TUNE = SCENARIOS / "tank_test_autopilot_tune.toml"


def test_a_user_controllers_params_are_tuned_from_failing_to_passing(tmp_path, capsys):
    """The shipped example (scenarios/tank_test_autopilot_tune.toml: the 20-line autopilot
    with k_psi = 4 on the tank test's first 20 s): two generations of six over k_psi, k_theta
    and k_z find params that pass the three hold statements, and the scenario written runs
    them."""
    out = tmp_path / "tuned"
    args = ["tune", str(AUTOPILOT_TUNE), "--budget", "12", "--population", "6"]
    assert main([*args, "--workers", "1", "--out", str(out)]) == 0, capsys.readouterr()
    report = json.loads((out / "tune.json").read_text())
    names = ["params.k_psi", "params.k_theta", "params.k_z"]
    assert report["searched"] == names and report["evaluations"] == 12
    assert report["start"] == {"params.k_psi": 4.0, "params.k_theta": 12.0, "params.k_z": 0.8}
    assert report["bounds"] == dict(zip(names, [[1, 100], [1, 100], [0.1, 5]], strict=True))
    assert report["scales"] == dict.fromkeys(names, "log")
    # From k_psi = 4: the heading hold fails by 3.35 of its bound (8.70 deg against 2 deg).
    assert report["start_margin"] == pytest.approx(-3.352, abs=1e-3)
    assert report["passed"] and report["best_margin"] == pytest.approx(0.430, abs=1e-3)
    assert all(c["pass"] for c in report["checks"]) and len(report["checks"]) == 3
    for n, (low, high) in report["bounds"].items():
        assert low <= report["best"][n] <= high
    # The file is a scenario extending the example with the params found: its run passes too.
    assert report["scenario_file"] == str(out / "gains.toml")
    tuned = load_scenario(out / "gains.toml")
    assert tuned.name == "tank_test_autopilot_tune_tuned"
    params = tuned.controller.params
    assert {f"params.{k}": params[k] for k in ("k_psi", "k_theta", "k_z")} == report["best"]
    assert (params["k_r"], params["k_q"]) == (6.0, 6.0)  # not searched: as the example has them
    run = run_scenario(tuned)
    assert [c["measured"] for c in run.paper_checks] == [c["measured"] for c in report["checks"]]


def _python_scenario(folder: Path, tune_table: str | None) -> Path:
    """The user autopilot on a 3 s tank test with one depth statement (over 1-3 s within
    0.5 m), and `tune_table` as its [tune] (None: no [tune])."""
    text = f'extends = "{SCENARIOS / "tank_test_autopilot.toml"}"\nname = "user_3s"\n'
    text += "[run]\nduration_s = 3.0\n" + (tune_table or "")
    text += '\n[[paper_checks]]\nid = "depth"\nstatement = "d"\nkind = "max_error"\n'
    text += 'signal = "depth"\nwindow_s = [1.0, 3.0]\nlimit = 0.5\n'
    path = folder / "user.toml"
    path.write_text(text, encoding="utf-8")
    return path


class _Recording(InProcess):
    """The in-process executor, keeping each run's overrides."""

    def __init__(self) -> None:
        super().__init__()
        self.overrides: list[dict] = []

    def run(self, fn, chunks, take):
        self.overrides += [over for chunk in chunks for _, _, over in chunk.runs]
        return super().run(fn, chunks, take)


def test_a_linear_scale_is_searched_within_its_bounds_and_each_member_is_a_params_override(
    tmp_path,
):
    """One generation of five over k_z on the linear scale in [0.2, 1.4]: each member runs
    with its value as a [controller.params] override alone (a batch of its own), the first the
    scenario's own 0.8, the other four the Latin hypercube's, one in each of four of the
    range's five equal strata (on the log scale they would crowd its low end)."""
    table = '[tune.params]\nk_z = { low = 0.2, high = 1.4, scale = "linear" }\nk_q = [1.0, 36.0]\n'
    sc = load_scenario(_python_scenario(tmp_path, table))
    ex = _Recording()
    result = tune(sc, executor=ex, budget=5, population=5, weights=["params.k_z"])
    assert result.controller == "python" and result.names == ("params.k_z",)
    assert result.bounds == {"params.k_z": (0.2, 1.4)} and result.scales == {"params.k_z": "linear"}
    assert result.start == {"params.k_z": 0.8} and result.evaluations == 5
    values = [o["controller"]["params"]["k_z"] for o in ex.overrides]
    assert ex.overrides == [{"controller": {"params": {"k_z": v}}} for v in values]  # k_z alone
    assert values[0] == 0.8 and all(0.2 <= v <= 1.4 for v in values)
    strata = {int((v - 0.2) / 0.24) for v in values[1:]}
    assert len(strata) == 4
    # The best member's checks are those of a run with its value as the override.
    over = {"controller": {"params": {"k_z": result.best["params.k_z"]}}}
    again = run_scenario(with_overrides(sc, over))
    assert [c["measured"] for c in result.checks] == [c["measured"] for c in again.paper_checks]
    assert result.weights() == {"params": {"k_z": result.best["params.k_z"]}}


def test_a_user_controllers_search_refuses_what_it_cannot_search(tmp_path, capsys):
    ex = InProcess()
    bare = load_scenario(_python_scenario(tmp_path, None))
    with pytest.raises(InputError, match=r"tune\.params: missing: tuning a type = \"python\""):
        tune(bare, executor=ex, budget=10)
    sc = load_scenario(_python_scenario(tmp_path, "[tune.params]\nk_z = [0.1, 5.0]\n"))
    with pytest.raises(InputError, match=r"--weights: unknown param 'params\.k_psi'"):
        tune(sc, executor=ex, budget=10, weights=["params.k_psi"])
    with pytest.raises(InputError, match=r"--weights: names no param"):
        tune(sc, executor=ex, budget=10, weights=[])
    code = main(["tune", str(sc.path), "--decades", "3", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 2 and "--decades: a Python controller is searched within" in err
    assert not (tmp_path / "o").exists()
