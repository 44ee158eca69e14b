"""What `auvsim tune` writes (sim/outputs/tune_files.py): the best weights as a weights file
that reads back to them, tune.json with the search and its checks, the convergence plot; all
or nothing, into a directory that holds a tune's files or nothing."""

from __future__ import annotations

import dataclasses
import json

import pytest

from controllers.config import Q_KEYS, load_lq_config
from controllers.depth_heading import load_depth_heading_gains
from controllers.pid import load_pid_gains
from sim.errors import InputError, shown_path
from sim.outputs.tune_files import (
    GAINS_NAME,
    PLOT_NAME,
    TUNE_NAME,
    WEIGHTS_NAME,
    check_tune_target,
    gains_file_text,
    is_tune_directory,
    params_scenario_text,
    tuning_file_text,
    weights_file_text,
    write_tune,
)
from sim.run.control import load_controller_config, load_pid_config
from sim.run.scenario import load_scenario
from sim.study.tune import (
    DEPTH_HEADING_GAINS,
    DEPTH_HEADING_NAMES,
    PID_NAMES,
    TuneResult,
    default_names,
    depth_heading_tuning,
)
from sim.tomlfile import read_toml
from tests.conftest import SCENARIOS, short_tank_test

REMUS_TUNING = SCENARIOS.parent / "models" / "remus100" / "controllers.toml"


@pytest.fixture
def result() -> TuneResult:
    """A search of R.uT and Q.Z that found R.uT = 0.25 and Q.Z = 3000 (no simulation: the
    result as the tuner hands it to the writer)."""
    sc = short_tank_test(3.0)
    config = load_controller_config(sc).config
    start = {f"Q.{k}": getattr(config.Q, k) for k in Q_KEYS} | {"R.uT": config.R.uT}
    return TuneResult(
        scenario=sc,
        names=("R.uT", "Q.Z"),
        start=start,
        bounds={"R.uT": (0.01, 100.0), "Q.Z": (20.0, 200000.0)},
        best={"R.uT": 0.25, "Q.Z": 3000.0},
        best_margin=0.12,
        best_outputs={"status": "ok"},
        budget=12,
        population=6,
        seed=0,
        decades=2.0,
        evaluations=12,
        start_margin=-0.4,
        history=[
            {
                "generation": 1,
                "evaluations": 6,
                "best": -0.1,
                "generation_median": -0.5,
                "generation_best": -0.1,
            },
            {
                "generation": 2,
                "evaluations": 12,
                "best": 0.12,
                "generation_median": 0.0,
                "generation_best": 0.12,
            },
        ],
        checks=[{"id": "c", "statement": "c", "measured": 0.01, "pass": True, "margin": 0.12}],
        check_status="ok",
    )


def test_the_weights_file_reads_back_to_the_best_weights(result, tmp_path):
    path = tmp_path / WEIGHTS_NAME
    path.write_text(weights_file_text(result))
    loaded = load_lq_config(path)
    assert loaded.config.R.uT == 0.25 and loaded.config.Q.Z == 3000.0
    start = load_controller_config(result.scenario).config
    assert loaded.config.Q.psi == start.Q.psi and loaded.config.design == start.design
    where = shown_path(result.scenario.path)  # the scenario as errors show it: portable
    assert loaded.provenance["Q.Z"].startswith(f"auvsim tune on {where}: ")
    assert (
        "2 decades, 12 simulations (seed 0); smallest normalised margin 0.1200"
        in loaded.provenance["R.uT"]
    )
    assert loaded.provenance["Q.psi"] == f"not tuned: as in {where}"
    # The tables the search leaves alone are the weights file's, so the file serves the LQG
    # and the reconfigured LQ too.
    base = load_controller_config(result.scenario)
    assert loaded.config.kalman == base.config.kalman
    assert loaded.config.reconfigured_Q == base.config.reconfigured_Q
    assert path.read_text().startswith("# LQ weights tuned by `auvsim tune` for tank_test")


def test_write_tune_writes_the_three_files_whole(result, tmp_path):
    out = tmp_path / "tuned"
    summary = write_tune(result, out)
    assert sorted(p.name for p in out.iterdir()) == sorted([WEIGHTS_NAME, TUNE_NAME, PLOT_NAME])
    assert json.loads((out / TUNE_NAME).read_text()) == summary
    assert summary["weights_file"] == str(out / WEIGHTS_NAME)
    assert summary["searched"] == ["R.uT", "Q.Z"] and summary["best"] == result.best
    assert summary["start"] == {"R.uT": result.start["R.uT"], "Q.Z": result.start["Q.Z"]}
    assert summary["bounds"] == {"R.uT": [0.01, 100.0], "Q.Z": [20.0, 200000.0]}
    assert summary["passed"] is True and summary["status"] == "ok"
    assert (out / PLOT_NAME).stat().st_size > 1000
    assert [p.name for p in tmp_path.iterdir()] == ["tuned"]  # nothing staged left beside it
    write_tune(result, out)  # a previous tune's directory is replaced
    assert is_tune_directory(out)


def test_a_directory_with_other_files_is_not_a_tunes(tmp_path):
    assert is_tune_directory(tmp_path)
    (tmp_path / WEIGHTS_NAME).write_text("x")
    assert is_tune_directory(tmp_path)
    (tmp_path / "notes.txt").write_text("mine")
    assert not is_tune_directory(tmp_path)
    with pytest.raises(InputError, match="--out: exists and is not a previous tune directory"):
        check_tune_target(tmp_path)
    assert check_tune_target(tmp_path / "new") == tmp_path / "new"


@pytest.fixture
def pid_result() -> TuneResult:
    """A PID search of heading.kp and pitch.kd that found 30 and 12 (no simulation)."""
    sc = short_tank_test(3.0, controller={"type": "pid"})
    config = load_pid_config(sc).config
    start = {n: config.value(n) for n in PID_NAMES}
    return TuneResult(
        scenario=sc,
        names=("heading.kp", "pitch.kd"),
        start=start,
        bounds={"heading.kp": (2.5, 250.0), "pitch.kd": (0.1, 10.0)},
        best={"heading.kp": 30.0, "pitch.kd": 12.0},
        best_margin=0.3,
        best_outputs={"status": "ok"},
        budget=12,
        population=6,
        seed=1,
        decades=1.0,
        evaluations=12,
        start_margin=0.1,
        history=[
            {
                "generation": 0,
                "evaluations": 12,
                "best": 0.3,
                "generation_median": 0.2,
                "generation_best": 0.3,
            }
        ],
        checks=[{"id": "c", "statement": "c", "measured": 0.01, "pass": True, "margin": 0.3}],
        check_status="ok",
        controller="pid",
    )


def test_a_pid_tune_writes_a_gains_file_that_reads_back_to_the_best_gains(pid_result, tmp_path):
    out = tmp_path / "tuned"
    summary = write_tune(pid_result, out)
    assert sorted(p.name for p in out.iterdir()) == sorted([GAINS_NAME, TUNE_NAME, PLOT_NAME])
    assert summary["gains_file"] == str(out / GAINS_NAME) and "weights_file" not in summary
    loaded = load_pid_gains(out / GAINS_NAME)
    start = load_pid_config(pid_result.scenario).config
    assert loaded.config.heading.kp == 30.0 and loaded.config.pitch.kd == 12.0
    assert loaded.config.speed == start.speed and loaded.config.depth == start.depth
    assert loaded.config.heading.ki == start.heading.ki
    assert "1 decades, 12 simulations (seed 1)" in loaded.provenance["heading.kp"]
    assert loaded.provenance["depth.pitch_limit"].startswith("not tuned: as in ")
    raw = (out / GAINS_NAME).read_text()
    assert raw.startswith("# PID gains tuned by `auvsim tune` for tank_test")
    assert 'unit = "rev/s per rad"' in gains_file_text(pid_result)
    assert is_tune_directory(out)


def test_the_convergence_plots_title_fits_with_every_weight_searched(result, tmp_path, monkeypatch):
    """A search of all ten LQ weights: the title write_tune gives the convergence plot names
    them all, and its rendered box lies inside the figure (on one line it would be cut off)."""
    from sim.outputs import sweep_plots

    names = (*(f"Q.{k}" for k in Q_KEYS), "R.uT")
    wide = dataclasses.replace(
        result,
        names=names,
        bounds={n: (result.start[n] / 100.0, result.start[n] * 100.0) for n in names},
    )
    drawn = []
    save = sweep_plots._save
    monkeypatch.setattr(
        sweep_plots, "_save", lambda fig, path: drawn.append(fig) or save(fig, path)
    )
    write_tune(wide, tmp_path / "tuned")
    [fig] = drawn
    [ax] = fig.axes
    fig.canvas.draw()
    box, frame = ax.title.get_window_extent(), fig.bbox
    assert frame.x0 <= box.x0 and box.x1 <= frame.x1, (box, frame)
    assert frame.y0 <= box.y0 and box.y1 <= frame.y1, (box, frame)
    text = ax.title.get_text()
    assert all(n in text for n in names) and text.startswith("auvsim tune tank_test")


@pytest.fixture
def autopilot_result() -> TuneResult:
    """A search of the REMUS autopilot's Kp_z and lam on scenarios/remus100_tune.toml (Kp_z =
    0.01 there) that found 0.2 and 0.15 (no simulation)."""
    sc = load_scenario(SCENARIOS / "remus100_tune.toml")
    _, gains = depth_heading_tuning(sc)
    start = {n: getattr(gains, n.split(".")[1]) for n in DEPTH_HEADING_NAMES}
    return TuneResult(
        scenario=sc,
        names=("depth_heading.Kp_z", "depth_heading.lam"),
        start=start,
        bounds={"depth_heading.Kp_z": (1e-4, 1.0), "depth_heading.lam": (1e-3, 10.0)},
        best={"depth_heading.Kp_z": 0.2, "depth_heading.lam": 0.15},
        best_margin=0.25,
        best_outputs={"status": "ok"},
        budget=12,
        population=6,
        seed=3,
        decades=2.0,
        evaluations=12,
        start_margin=-2.887,
        history=[
            {
                "generation": 0,
                "evaluations": 12,
                "best": 0.25,
                "generation_median": -1.0,
                "generation_best": 0.25,
            }
        ],
        checks=[{"id": "c", "statement": "c", "measured": 0.75, "pass": True, "margin": 0.25}],
        check_status="ok",
        controller="depth_heading",
    )


def test_an_autopilot_tune_writes_a_tuning_file_that_reads_back_to_the_best_gains(
    autopilot_result, tmp_path
):
    out = tmp_path / "tuned"
    summary = write_tune(autopilot_result, out)
    assert sorted(p.name for p in out.iterdir()) == sorted([GAINS_NAME, TUNE_NAME, PLOT_NAME])
    assert summary["tuning_file"] == str(out / GAINS_NAME)
    assert "gains_file" not in summary and "weights_file" not in summary
    assert summary["start"] == {"depth_heading.Kp_z": 0.01, "depth_heading.lam": 0.1}
    shipped = load_depth_heading_gains(REMUS_TUNING)
    loaded = load_depth_heading_gains(out / GAINS_NAME)
    assert loaded.Kp_z == 0.2 and loaded.lam == 0.15
    assert loaded.actuators == shipped.actuators
    untouched = ("wn_d", "zeta_d", "r_max", "phi_b", "K_d", "K_sigma", "K_nomoto", "T_nomoto")
    untouched += ("wn_d_z", "T_z", "Kp_theta", "Kd_theta", "Ki_theta", "K_w", "propeller_rps")
    for key in untouched:
        assert getattr(loaded, key) == getattr(shipped, key), key
        assert (
            loaded.provenance[f"depth_heading.{key}"] == shipped.provenance[f"depth_heading.{key}"]
        )
    how = loaded.provenance["depth_heading.Kp_z"]
    assert how == loaded.provenance["depth_heading.lam"]
    where = shown_path(autopilot_result.scenario.path)  # as errors show it: portable
    assert how.startswith(
        f"tuned by `auvsim tune {where} --budget 12 --population 6 "
        "--decades 2 --seed 3 --weights depth_heading.Kp_z,depth_heading.lam`"
    )
    assert how.endswith("12 simulations; smallest normalised margin 0.2500 (from -2.8870)")
    # Units as the shipped file has them, and the file names where it came from.
    raw = read_toml(out / GAINS_NAME)
    assert raw["depth_heading"]["Kp_z"]["unit"] == "rad/m"
    head = (out / GAINS_NAME).read_text().splitlines()[:2]
    assert head == [
        "# The depth-and-heading autopilot's gains tuned by `auvsim tune` for remus100_tune",
        f"# ({where}), from {shown_path(REMUS_TUNING)}.",
    ]
    assert is_tune_directory(out)


def test_a_gain_the_scenario_gave_but_the_search_left_is_written_as_given(
    autopilot_result, tmp_path
):
    """Kp_z = 0.01 is the scenario's, not the shipped file's: a search of lam alone writes
    Kp_z = 0.01 saying so, so that a scenario naming the file without the override runs what
    the tune ran."""
    only_lam = dataclasses.replace(
        autopilot_result,
        names=("depth_heading.lam",),
        bounds={"depth_heading.lam": (1e-3, 10.0)},
        best={"depth_heading.lam": 0.15},
    )
    path = tmp_path / GAINS_NAME
    path.write_text(tuning_file_text(only_lam))
    loaded = load_depth_heading_gains(path)
    assert loaded.Kp_z == 0.01 and loaded.lam == 0.15
    where = shown_path(only_lam.scenario.path)
    assert loaded.provenance["depth_heading.Kp_z"] == (
        f"not tuned: from {where} [controller.depth_heading] Kp_z"
    )


def test_a_default_autopilot_search_is_written_without_its_weights(autopilot_result, tmp_path):
    """The eight default gains searched: the command in each source leaves --weights out (the
    same command reproduces the same search)."""
    names = default_names(autopilot_result)
    assert names == DEPTH_HEADING_GAINS  # none of the eight is 0 in remus100_tune.toml
    every = dataclasses.replace(
        autopilot_result,
        names=names,
        bounds={n: (1e-3, 1e3) for n in names},
        best={n: 2.0 * autopilot_result.start[n] for n in names},
    )
    path = tmp_path / GAINS_NAME
    path.write_text(tuning_file_text(every))
    loaded = load_depth_heading_gains(path)
    where = shown_path(every.scenario.path)
    assert loaded.provenance["depth_heading.K_w"] == (
        f"tuned by `auvsim tune {where} --budget 12 --population 6 --decades 2 --seed 3`: "
        "differential evolution over log10 of the gains searched, 12 simulations; smallest "
        "normalised margin 0.2500 (from -2.8870)"
    )
    assert loaded.K_w == 10.0 and loaded.Kp_z == 0.02 and loaded.wn_d == 0.1


# --- a user's Python controller: a scenario extending the one tuned ----------------------------
@pytest.fixture
def python_result() -> TuneResult:
    """A search of the user autopilot's k_psi (log) and k_z (linear) on
    scenarios/tank_test_autopilot_tune.toml that found 49.7 and 0.45 (no simulation)."""
    sc = load_scenario(SCENARIOS / "tank_test_autopilot_tune.toml")
    return TuneResult(
        scenario=sc,
        names=("params.k_psi", "params.k_z"),
        start={"params.k_psi": 4.0, "params.k_z": 0.8},
        bounds={"params.k_psi": (1.0, 100.0), "params.k_z": (0.1, 5.0)},
        best={"params.k_psi": 49.7, "params.k_z": 0.45},
        best_margin=0.43,
        best_outputs={"status": "ok"},
        budget=12,
        population=6,
        seed=2,
        decades=2.0,
        evaluations=12,
        start_margin=-3.35,
        history=[
            {
                "generation": 0,
                "evaluations": 12,
                "best": 0.43,
                "generation_median": -1.0,
                "generation_best": 0.43,
            }
        ],
        checks=[{"id": "c", "statement": "c", "measured": 0.02, "pass": True, "margin": 0.43}],
        check_status="ok",
        controller="python",
        scales={"params.k_psi": "log", "params.k_z": "linear"},
    )


def test_a_python_controllers_tune_writes_a_scenario_that_runs_the_best_params(
    python_result, tmp_path
):
    out = tmp_path / "tuned"
    summary = write_tune(python_result, out)
    assert sorted(p.name for p in out.iterdir()) == sorted([GAINS_NAME, TUNE_NAME, PLOT_NAME])
    assert summary["scenario_file"] == str(out / GAINS_NAME)
    assert not {"gains_file", "weights_file", "tuning_file"} & set(summary)
    assert summary["scales"] == {"params.k_psi": "log", "params.k_z": "linear"}
    assert summary["bounds"] == {"params.k_psi": [1.0, 100.0], "params.k_z": [0.1, 5.0]}
    tuned = load_scenario(out / GAINS_NAME)
    assert tuned.name == "tank_test_autopilot_tune_tuned"
    assert tuned.extends == str((SCENARIOS / "tank_test_autopilot_tune.toml").resolve())
    # The searched params as found, the others (and the controller) as the scenario has them.
    assert tuned.controller.params == {
        "k_psi": 49.7, "k_r": 6.0, "k_z": 0.45, "k_theta": 12.0, "k_q": 6.0,
    }  # fmt: skip
    assert tuned.controller.type == "python" and str(tuned.controller.entry).endswith(
        "autopilot.py:make"
    )
    assert tuned.tune == python_result.scenario.tune
    text = (out / GAINS_NAME).read_text()
    shown = shown_path(python_result.scenario.path)
    # Not the default search (k_theta left out): the command names the params searched.
    assert (
        f"#   auvsim tune {shown} --budget 12 --population 6 --seed 2 "
        "--weights params.k_psi,params.k_z\n" in text
    )
    assert "#   k_z: 0.8 -> 0.45 (searched in [0.1, 5], linear scale)\n" in text
    assert "smallest normalised margin 0.4300 (from -3.3500)" in text


def test_a_default_python_search_is_written_without_its_weights(python_result, tmp_path):
    names = ("params.k_psi", "params.k_theta", "params.k_z")
    assert default_names(python_result) == names
    full = dataclasses.replace(
        python_result,
        names=names,
        start={**python_result.start, "params.k_theta": 12.0},
        best={**python_result.best, "params.k_theta": 60.0},
        bounds={**python_result.bounds, "params.k_theta": (1.0, 100.0)},
    )
    text = params_scenario_text(full)
    assert "--seed 2\n" in text and "--weights" not in text
