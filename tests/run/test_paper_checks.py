"""The paper's statements checked on a run (sim/run/paper_checks.py): each kind against an
independent computation on the trajectory, the lines `auvsim run` prints with their units, and
the statements a run that ended early never reached."""

from __future__ import annotations

import json
import math
import re
from types import SimpleNamespace

import numpy as np
import pytest

from sim.cli import main
from sim.dynamics.kinematics import wrap_angle
from sim.run.paper_checks import (
    describe,
    evaluate,
    longest_run,
    normalised_margin,
    saturation_mask,
)
from sim.run.runner import run_scenario
from sim.run.sections.paper_checks import PaperCheck
from tests.conftest import SCENARIOS, short_tank_test
from tests.outputs.remus_runs import remus_run


def run_cli(*args: str) -> int:
    return main(list(args))


def _scenario(tmp_path, text: str):
    p = tmp_path / "bad.toml"
    p.write_text(text)
    return p


GOOD = (SCENARIOS / "open_loop_cruise.toml").read_text()


ROLL_CHECK = """
[[paper_checks]]
id = "roll_late"
statement = "The mean roll over 20-30 s is 0 +- 1 deg"
kind = "mean_in_window"
signal = "roll"
window_s = [20.0, 30.0]
target = 0.0
limit = 1.0

[[paper_checks]]
id = "saturated"
statement = "All four propellers saturated together for 1 s"
kind = "all_saturated"
window_s = [0.0, 30.0]
min_duration_s = 1.0
"""


def test_paper_checks_of_a_run_that_ended_early_are_not_measured(tmp_path, capsys):
    """The run diverges in its first step: a statement about 20-30 s has nothing to measure
    (it neither passes nor breaks the run's outputs with NaN), and a saturation that lasted
    no time has no start time (null, not NaN)."""
    text = GOOD.replace(
        "[initial]\n", "[vehicle.overrides.thrust]\nu_low = 1e-9\n\n[initial]\n"
    ).replace("n_rps = [2.6, 2.6, 2.6, 2.6]", "n_rps = [5.2, 5.2, 5.2, 5.2]")
    out = tmp_path / "out"
    assert run_cli("run", str(_scenario(tmp_path, text + ROLL_CHECK)), "--out", str(out)) == 3
    assert (
        "  [FAIL] The mean roll over 20-30 s is 0 +- 1 deg: measured none (not reached) "
        "(target 0 +- 1 deg)" in (capsys.readouterr().out.splitlines())
    )
    roll, saturated = json.loads((out / "summary.json").read_text())["paper_checks"]
    assert (roll["measured"], roll["pass"]) == (None, False)
    assert saturated["measured"] == 0.0 and saturated["start_s"] is None
    assert saturated["pass"] is False


def test_paper_checks_print_their_units(tmp_path, capsys):
    assert (
        main(["run", str(SCENARIOS / "tank_test.toml"), "--out", str(tmp_path / "r"), "--no-rrd"])
        == 0
    )
    lines = [line.strip() for line in capsys.readouterr().out.splitlines()]
    checks = [line for line in lines if line.startswith("[pass]") or line.startswith("[FAIL]")]
    assert len(checks) == 8
    assert any(
        re.search(r"depth .*: measured 0\.03\d+ m \(limit 0\.05 m\)$", line) for line in checks
    )
    assert any(re.search(r"measured 4\.8 s from t = 20 s \(at least 1 s\)$", c) for c in checks)
    assert any(re.search(r"measured 8\.\d+ deg \(target 8\.4 \+- 0\.5 deg\)$", c) for c in checks)
    assert any(
        re.search(r"measured 0\.5\d+ m/s at t = 2\d\.\d s \(range 0\.35 to 0\.65 m/s\)$", c)
        for c in checks
    )
    summary = json.loads((tmp_path / "r" / "summary.json").read_text())
    units = {c["id"]: c["unit"] for c in summary["paper_checks"]}
    assert units == {
        "depth_hold": "m",
        "heading_hold": "deg",
        "speed_at_20s": "m/s",
        "all_four_saturated": "s",
        "speed_dip": "m/s",
        "speed_recovered": "m/s",
        "heading_recovered": "deg",
        "roll_bias": "deg",
    }


# --- each kind against the trajectory --------------------------------------------------------
CHECKS = [
    {
        "id": "depth",
        "statement": "depth",
        "kind": "max_error",
        "signal": "depth",
        "window_s": [2.0, 5.0],
        "limit": 0.5,
    },
    {
        "id": "heading",
        "statement": "heading",
        "kind": "max_error",
        "signal": "heading",
        "window_s": [0.0, 6.0],
        "limit": 20.0,
    },
    {
        "id": "speed_at",
        "statement": "speed",
        "kind": "error_at",
        "signal": "speed",
        "t_s": 4.04,
        "limit": 0.9,
    },
    {
        "id": "slowest",
        "statement": "slow",
        "kind": "min_in_window",
        "signal": "speed",
        "window_s": [1.0, 6.0],
        "range": [0.0, 0.3],
    },
    {
        "id": "roll",
        "statement": "roll",
        "kind": "mean_in_window",
        "signal": "roll",
        "window_s": [1.0, 6.0],
        "target": 8.4,
        "limit": 10.0,
    },
    {
        "id": "together",
        "statement": "all four",
        "kind": "all_saturated",
        "window_s": [0.0, 6.0],
        "min_duration_s": 0.5,
    },
]


@pytest.fixture(scope="module")
def checked():
    r = run_scenario(short_tank_test(6.0, paper_checks=CHECKS))
    return r, {c["id"]: c for c in r.paper_checks}


def test_each_kind_measures_what_its_statement_says(checked):
    r, c = checked
    t = r.column("t")
    win = (t >= 2.0 - 1e-9) & (t <= 5.0 + 1e-9)
    assert c["depth"]["measured"] == np.abs(r.column("z") - r.column("z_cmd"))[win].max()
    heading = np.degrees(wrap_angle(r.column("psi") - r.column("psi_cmd")))
    assert c["heading"]["measured"] == pytest.approx(np.abs(heading).max(), rel=1e-12)
    k = int(np.argmin(np.abs(t - 4.04)))  # the nearest sample, 4.0 s
    assert c["speed_at"]["t_s"] == pytest.approx(4.0)
    assert c["speed_at"]["measured"] == abs(r.column("u")[k] - 1.0)
    late = t >= 1.0 - 1e-9
    u = r.column("u")
    assert c["slowest"]["measured"] == u[late].min()
    assert c["slowest"]["t_s"] == t[late][np.argmin(u[late])]
    assert c["roll"]["measured"] == pytest.approx(
        np.degrees(r.column("phi"))[late].mean(), rel=1e-12
    )
    mask = saturation_mask(r).all(axis=1)
    assert (c["together"]["measured"], c["together"]["start_s"]) == longest_run(t, mask)
    assert c["together"]["measured"] > 0.5  # the start from rest saturates all four
    # The verdicts follow from the values and the bounds.
    assert c["depth"]["pass"] is (c["depth"]["measured"] <= 0.5)
    assert c["slowest"]["pass"] is (0.0 <= c["slowest"]["measured"] <= 0.3)
    assert c["roll"]["pass"] is (abs(c["roll"]["measured"] - 8.4) <= 10.0)
    assert c["together"]["pass"] is True
    assert {x["unit"] for x in c.values()} == {"m", "deg", "m/s", "s"}
    assert c["together"]["unit"] == "s" and c["heading"]["unit"] == "deg"


def test_checked_statements_are_typed_and_give_summary_json_as_dict(checked):
    """Issue 28: `c.passed` where `c["pass"]` was; `as_dict()` is summary.json's entry."""
    r, c = checked
    for check in r.paper_checks:
        assert check.passed is check["pass"]
        assert check.measured == check["measured"] and check.unit == check["unit"]
        assert check.statement == check["statement"] and check.id == check["id"]
        assert check.limit == check.get("limit")
        plain = check.as_dict()
        assert type(plain) is dict and plain == check
        assert json.loads(json.dumps(plain)) == json.loads(json.dumps(check))
    assert c["slowest"].range == [0.0, 0.3] and c["slowest"].limit is None
    assert c["roll"].target == 8.4 and c["together"].start_s == c["together"]["start_s"]
    assert "pass" in repr(c["together"]) and "s)" in repr(c["together"])
    # every other record of the run has the same two forms
    for record in (r.sensors, r.guidance, r.navigation, r.faults, r.surface_effects):
        if record is not None:
            assert record.as_dict() == record.as_json()


def test_the_longest_run_of_a_mask_and_when_it_starts():
    t = np.arange(10) * 0.1
    mask = np.array([0, 1, 1, 0, 1, 1, 1, 0, 0, 1], dtype=bool)
    assert longest_run(t, mask) == pytest.approx((0.3, 0.4))
    duration, start = longest_run(t, np.zeros(10, dtype=bool))
    assert duration == 0.0 and math.isnan(start)
    assert longest_run(t, np.ones(10, dtype=bool)) == pytest.approx((1.0, 0.0))


@pytest.mark.parametrize(
    ("check", "measured", "margin"),
    [
        ({"kind": "max_error", "signal": "depth", "window_s": [0, 1], "limit": 0.05}, 0.01, 0.8),
        ({"kind": "max_error", "signal": "depth", "window_s": [0, 1], "limit": 0.05}, 0.1, -1.0),
        ({"kind": "error_at", "signal": "speed", "t_s": 1.0, "limit": 0.05}, 0.05, 0.0),
        (
            {
                "kind": "mean_in_window",
                "signal": "roll",
                "window_s": [0, 1],
                "target": 8.4,
                "limit": 0.5,
            },
            8.65,
            0.5,
        ),
        (
            {"kind": "min_in_window", "signal": "speed", "window_s": [0, 1], "range": [0.35, 0.65]},
            0.5,
            1.0,
        ),
        (
            {"kind": "min_in_window", "signal": "speed", "window_s": [0, 1], "range": [0.35, 0.65]},
            0.35,
            0.0,
        ),
        (
            {"kind": "min_in_window", "signal": "speed", "window_s": [0, 1], "range": [0.35, 0.65]},
            0.3,
            -1 / 3,
        ),
        ({"kind": "all_saturated", "window_s": [0, 1], "min_duration_s": 1.0}, 2.0, 1.0),
        ({"kind": "all_saturated", "window_s": [0, 1], "min_duration_s": 0.0}, 0.4, 0.4),
        (
            {"kind": "max_error", "signal": "depth", "window_s": [0, 1], "limit": 0.05},
            None,
            math.nan,
        ),
    ],
)
def test_the_normalised_margin_of_each_kind(check, measured, margin):
    pc = PaperCheck(id="x", statement="x", **check)
    got = normalised_margin(pc, measured)
    if math.isnan(margin):
        assert math.isnan(got)
    else:
        assert got == pytest.approx(margin, abs=1e-12)


def test_describe_writes_every_value_with_its_unit():
    assert (
        describe(
            {
                "statement": "Depth held",
                "unit": "m",
                "measured": 0.0312,
                "limit": 0.05,
                "pass": True,
            }
        )
        == "[pass] Depth held: measured 0.0312 m (limit 0.05 m)"
    )
    assert (
        describe(
            {
                "statement": "Dip",
                "unit": "m/s",
                "measured": 0.51,
                "t_s": 21.3,
                "range": [0.35, 0.65],
                "pass": True,
            }
        )
        == "[pass] Dip: measured 0.51 m/s at t = 21.3 s (range 0.35 to 0.65 m/s)"
    )
    assert (
        describe(
            {
                "statement": "Roll",
                "unit": "deg",
                "measured": 9.2,
                "target": 8.4,
                "limit": 0.5,
                "pass": False,
            }
        )
        == "[FAIL] Roll: measured 9.2 deg (target 8.4 +- 0.5 deg)"
    )
    assert (
        describe(
            {
                "statement": "All four",
                "unit": "s",
                "measured": 4.8,
                "limit": 1.0,
                "start_s": 20.0,
                "pass": True,
            }
        )
        == "[pass] All four: measured 4.8 s from t = 20 s (at least 1 s)"
    )


def _trajectory(vehicle):
    """A run's columns by hand: 11 samples, 0.1 s apart, every value a plain number."""
    t = np.arange(11) * 0.1
    rng = np.random.default_rng(5)
    n_max = vehicle.params.thrust.n_max
    saturated = np.array([0, 1, 1, 1, 0, 1, 1, 0, 0, 0, 0], dtype=bool)
    cols = {
        "t": t,
        "u": 1.0 + rng.normal(0, 0.1, 11),
        "u_cmd": np.full(11, 1.0),
        "z": 0.5 + rng.normal(0, 0.05, 11),
        "z_cmd": np.full(11, 0.5),
        "psi": rng.normal(1.0, 0.05, 11),
        "psi_cmd": np.full(11, 1.0),
        "phi": np.radians(8.4 + rng.normal(0, 0.5, 11)),
    }
    K = vehicle.params.thrust.count
    for i in range(1, K + 1):
        cols[f"n{i}"] = np.where(saturated, n_max, 2.0)
    t_ = vehicle.params.thrust
    return SimpleNamespace(
        column=cols.__getitem__,
        partial=False,
        vehicle=vehicle,
        thrusters=K,
        actuator_columns=tuple(f"n{i}" for i in range(1, K + 1)),
        thruster_limits=lambda: (np.full(K, t_.n_min), np.full(K, t_.n_max)),
    )


@pytest.mark.parametrize(
    ("check", "bound", "beyond"),
    [
        ({"kind": "max_error", "signal": "depth", "window_s": [0.2, 0.8]}, "limit", -1),
        ({"kind": "max_error", "signal": "heading", "window_s": [0.0, 1.0]}, "limit", -1),
        ({"kind": "error_at", "signal": "speed", "t_s": 0.5}, "limit", -1),
        (
            {"kind": "mean_in_window", "signal": "roll", "window_s": [0.1, 0.9], "target": 8.0},
            "limit",
            -1,
        ),
        ({"kind": "min_in_window", "signal": "speed", "window_s": [0.0, 1.0]}, "range.lo", 1),
        ({"kind": "min_in_window", "signal": "speed", "window_s": [0.0, 1.0]}, "range.hi", -1),
        ({"kind": "all_saturated", "window_s": [0.0, 1.0]}, "min_duration_s", 1),
    ],
    ids=[
        "max_error",
        "max_error_heading",
        "error_at",
        "mean_in_window",
        "min_in_window_lo",
        "min_in_window_hi",
        "all_saturated",
    ],
)
def test_a_value_at_its_bound_passes_and_one_ulp_beyond_fails(vehicle, check, bound, beyond):
    """Every bound is inclusive: the statement's bound set to what the run measured (its
    error, the distance of a mean from its target, a range's end, a saturation's length)
    passes, and the bound moved one ulp past it fails."""
    result = _trajectory(vehicle)
    base = {"id": "x", "statement": "x", **check}

    def with_bound(value):
        if bound == "range.lo":
            return {"range": [value, 1e3]}
        if bound == "range.hi":
            return {"range": [-1e3, value]}
        return {bound: value}

    loose = {"range.lo": -1e3, "range.hi": 1e3, "limit": 1e3, "min_duration_s": 0.0}[bound]
    probe = evaluate(PaperCheck(**base, **with_bound(loose)), result)
    measured = probe["measured"]
    assert probe["pass"] and measured is not None and measured > 0
    at = abs(measured - check["target"]) if check["kind"] == "mean_in_window" else measured
    past = math.nextafter(at, beyond * math.inf)

    on = evaluate(PaperCheck(**base, **with_bound(at)), result)
    off = evaluate(PaperCheck(**base, **with_bound(past)), result)
    assert on["measured"] == off["measured"] == measured
    assert on["pass"] is True and off["pass"] is False


def test_a_statement_about_the_speed_itself_holds_without_a_speed_command(tmp_path):
    """A run told its actuators, not a speed (the REMUS 100 of tests/outputs/remus_runs.py:
    no u_cmd, no z_cmd, no psi_cmd): its mean speed, its least depth and the longest time its
    actuators sat at their limits together are measured; an error from a command it has not
    is refused."""
    result = remus_run(tmp_path)
    assert "u_cmd" not in result.columns and "psi_cmd" not in result.columns
    t, u, z = result.column("t"), result.column("u"), result.column("z")
    late = (t >= 2.0 - 1e-9) & (t <= 4.0 + 1e-9)
    mean = evaluate(
        PaperCheck(
            id="speed",
            statement="mean speed",
            kind="mean_in_window",
            signal="speed",
            window_s=[2.0, 4.0],
            target=1.9,
            limit=0.1,
        ),
        result,
    )
    assert mean["measured"] == pytest.approx(u[late].mean(), rel=1e-12)
    assert mean["measured"] == pytest.approx(1.9, abs=0.1) and mean["pass"] is True
    shallowest = evaluate(
        PaperCheck(
            id="depth",
            statement="least depth",
            kind="min_in_window",
            signal="depth",
            window_s=[2.0, 4.0],
            range=[4.0, 6.0],
        ),
        result,
    )
    assert shallowest["measured"] == z[late].min()
    together = evaluate(
        PaperCheck(
            id="all",
            statement="all three at a limit together",
            kind="all_saturated",
            window_s=[0.0, 4.0],
            min_duration_s=0.1,
        ),
        result,
    )
    # The rudder sits at its limit from 1.2 s, the stern planes and the propeller never.
    assert together["measured"] == 0.0 and together["pass"] is False
    with pytest.raises(ValueError, match="no command of its heading"):
        evaluate(
            PaperCheck(
                id="heading",
                statement="heading error",
                kind="max_error",
                signal="heading",
                window_s=[0.0, 4.0],
                limit=1.0,
            ),
            result,
        )
