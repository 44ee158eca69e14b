"""Bad controller input: a clean one-line error naming the key, exit code 2, no output."""

from __future__ import annotations

import re

import pytest

from sim.cli import main

from .conftest import MODELS, SCENARIOS

TANK = (SCENARIOS / "tank_test.toml").read_text()
WEIGHTS = (MODELS / "dusauv_lq.toml").read_text()


def _run(tmp_path, text: str, capsys) -> tuple[int, str]:
    path = tmp_path / "s.toml"
    path.write_text(text)
    code = main(["run", str(path), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip()
    assert not (tmp_path / "out").exists()
    assert len(err.splitlines()) == 1
    return code, err


@pytest.mark.parametrize(
    ("edit", "needle"),
    [
        (
            lambda s: s.replace(
                '[controller]\ntype = "lq"\n', '[controller]\ntype = "lq"\nQ = { psi = -1.0 }\n'
            ),
            "controller.Q.psi",
        ),
        (
            lambda s: s.replace(
                '[controller]\ntype = "lq"\n', '[controller]\ntype = "lq"\nR = { uT = 0.0 }\n'
            ),
            "controller.R.uT",
        ),
        (
            lambda s: s.replace(
                '[controller]\ntype = "lq"\n', '[controller]\ntype = "lq"\nQ = { bogus = 1.0 }\n'
            ),
            "controller.Q.bogus: unknown key",
        ),
        (lambda s: s.replace("speed_mps = 1.0", "speed_mps = 0.0"), "commands[0].speed_mps"),
        (lambda s: s.replace("speed_mps = 1.0", "speed_mps = -1.0"), "commands[0].speed_mps"),
        (lambda s: s.replace("depth_m = 0.5", "depth_m = 3.2"), "commands[0].depth_m"),
        (lambda s: s.replace("depth_m = 0.5", "depth_m = nan"), "commands[0].depth_m"),
        (
            lambda s: s.replace("t_s = 20.0\nheading_deg", "t_s = 0.0\nheading_deg"),
            "commands[1].t_s",
        ),
        (
            lambda s: s.replace('[controller]\ntype = "lq"\n', ""),
            "controller: give exactly one driver",
        ),
    ],
    ids=[
        "Q-negative",
        "R-zero",
        "Q-unknown",
        "speed-zero",
        "speed-negative",
        "below-floor",
        "depth-nan",
        "times-out-of-order",
        "commands-without-controller",
    ],
)
def test_bad_controller_input(tmp_path, capsys, edit, needle):
    code, err = _run(tmp_path, edit(TANK), capsys)
    assert code == 2
    assert needle in err
    assert "s.toml" in err


def test_depth_below_the_floor_names_the_floor(tmp_path, capsys):
    code, err = _run(tmp_path, TANK.replace("depth_m = 0.5", "depth_m = 3.2"), capsys)
    assert code == 2 and re.search(r"basin floor \(Z = 2\.8 m\)", err)


def test_weights_file_that_is_not_positive_semidefinite(tmp_path, capsys):
    bad = tmp_path / "w.toml"
    bad.write_text(WEIGHTS.replace("theta = { value = 100.0", "theta = { value = -100.0"))
    text = TANK.replace(
        '[controller]\ntype = "lq"\n', f'[controller]\ntype = "lq"\nweights = "{bad}"\n'
    )
    code, err = _run(tmp_path, text, capsys)
    assert code == 2 and "w.toml: Q.theta" in err and "greater than or equal to 0" in err


def test_gains_command(capsys):
    assert main(["gains", "--speed", "1.0"]) == 0
    out = capsys.readouterr().out
    assert "K_x (eq. 18)" in out and "K_i (eq. 19)" in out
    radius = float(re.search(r"spectral radius ([0-9.]+)", out).group(1))
    assert 0.9 < radius < 1.0
    capsys.readouterr()
    for speed in ("-1", "0", "nan", "1e9", "2.01"):
        assert main(["gains", "--speed", speed]) == 2
        err = capsys.readouterr().err.strip()
        # The design speed is at fault, not the weights: the top speed n_max u0/n0 = 2 m/s.
        assert err.startswith("auvsim: error: --speed: "), err
        assert "0 < U <= 2 m/s, the top speed" in err and len(err.splitlines()) == 1
    assert main(["gains", "--speed", "2"]) == 0  # the top speed itself is a steady speed


def test_speed_command_above_the_top_speed(tmp_path, capsys):
    code, err = _run(tmp_path, TANK.replace("speed_mps = 1.0", "speed_mps = 3.0"), capsys)
    assert code == 2
    assert "s.toml: commands[0].speed_mps: 3 m/s is above the vehicle's top speed 2 m/s" in err


def test_top_speed_follows_the_vehicle_overrides(tmp_path, capsys):
    # n_max = 3.9 rev/s: the top speed is 1.5 m/s, and a 1.6 m/s command is refused...
    slow = TANK.replace(
        "roll_bias_deg = 8.4", "roll_bias_deg = 8.4\n[vehicle.overrides.thrust]\nn_max = 3.9"
    )
    text = slow.replace("speed_mps = 1.0", "speed_mps = 1.6")
    code, err = _run(tmp_path, text, capsys)
    assert (
        code == 2 and "commands[0].speed_mps: 1.6 m/s is above the vehicle's top speed 1.5" in err
    )
    # ...and so is the shipped gain schedule, which reaches 2 m/s: its first speed above 1.5.
    code, err = _run(tmp_path, slow, capsys)
    assert code == 2
    assert "dusauv_lq.toml: design.schedule_speeds_mps[6]: 2 m/s is not a steady speed" in err


def test_a_control_period_other_than_the_design_sample_is_refused(tmp_path, capsys):
    text = TANK.replace("control_dt_s = 0.1", "control_dt_s = 0.05")
    code, err = _run(tmp_path, text, capsys)
    assert code == 2 and "s.toml: run.control_dt_s: 0.05 s is not the LQ design's sample" in err


def test_a_failing_design_blames_the_scenario_weights(tmp_path, capsys):
    zero = ", ".join(f"{k} = 0.0" for k in ("u", "q", "r", "Z", "theta", "psi"))
    zero += ", int_u = 0.0, int_Z = 0.0, int_psi = 0.0"
    text = TANK.replace(
        '[controller]\ntype = "lq"\n', f'[controller]\ntype = "lq"\nQ = {{ {zero} }}\n'
    )
    code, err = _run(tmp_path, text, capsys)
    assert code == 2 and "s.toml: controller.Q: the LQ closed loop at 0.25 m/s is not stable" in err
