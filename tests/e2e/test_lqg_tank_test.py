"""The section-5 tank test on noisy instruments: the plain LQ on raw readings against the LQG
(the Kalman filter between the instruments and the LQ), at the paper grade and a degraded one
(scenarios/tank_test_noisy.toml, tank_test_degraded.toml; docs/estimation.md)."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from controllers.estimator import applied_input, prediction_residuals
from sim.run.control import build_control
from sim.run.runner import run_scenario
from sim.run.scenario import load_scenario, parse_scenario
from sim.run.setup import setup
from sim.tomlfile import read_toml
from tests.conftest import SCENARIOS

TANK = SCENARIOS / "tank_test.toml"


NOISY = SCENARIOS / "tank_test_noisy.toml"


DEGRADED = SCENARIOS / "tank_test_degraded.toml"


STATES = ("u", "q", "r", "z", "theta", "psi")


def _variant(path, *, grade=None, estimator=None, design=None, dropouts=None):
    data = copy.deepcopy(read_toml(path))
    if grade is not None:
        data.setdefault("sensors", {})["grade"] = grade
    if estimator is not None:
        data["controller"]["estimator"] = estimator
    if design is not None:
        data["controller"]["estimator_grade"] = design
    if dropouts is not None:
        data["sensors"]["dvl_dropouts_s"] = dropouts
    return run_scenario(parse_scenario(data, path))


def total_variation(result) -> float:
    """Sum over the four propellers of sum_k |n_i[k+1] - n_i[k]| (rev/s)."""
    n = np.stack([result.column(f"n{i}") for i in range(1, 5)], axis=1)
    return float(np.abs(np.diff(n, axis=0)).sum())


@pytest.fixture(scope="module")
def runs():
    """The runs of the activity measure: each controller with noisy and with ideal sensors.
    The LQG with ideal sensors keeps the filter designed for the noisy grade."""
    return {
        "ideal": run_scenario(load_scenario(TANK)),
        ("lq", "paper"): _variant(TANK, grade="paper"),
        ("lqg", "paper"): run_scenario(load_scenario(NOISY)),
        ("lqg-ideal", "paper"): _variant(NOISY, grade="ideal", design="paper"),
        ("lq", "degraded"): _variant(TANK, grade="degraded"),
        ("lqg", "degraded"): run_scenario(load_scenario(DEGRADED)),
        ("lqg-ideal", "degraded"): _variant(DEGRADED, grade="ideal", design="degraded"),
    }


def activity(runs) -> dict[tuple[str, str], float]:
    """Noise-induced propeller activity: TV(noisy) - TV(ideal sensors), same controller."""
    ideal = total_variation(runs["ideal"])
    out = {}
    for grade in ("paper", "degraded"):
        out[("lq", grade)] = total_variation(runs[("lq", grade)]) - ideal
        out[("lqg", grade)] = total_variation(runs[("lqg", grade)]) - total_variation(
            runs[("lqg-ideal", grade)]
        )
    return out


def failed(result) -> list[str]:
    return [c["id"] for c in result.paper_checks if not c["pass"]]


def test_the_lqg_cuts_the_noise_induced_activity_at_both_grades(runs):
    a = activity(runs)
    summary = {f"{c} {g}": round(v, 1) for (c, g), v in a.items()}
    # At the degraded grade the plain LQ chatters: its noise-induced activity is tens of times
    # the whole activity of the ideal run, and it loses section-5 statements.
    assert a[("lq", "degraded")] > 20 * total_variation(runs["ideal"]), summary
    assert failed(runs[("lq", "degraded")]), summary
    # The criterion: at the degraded grade the LQG's is >= 5x smaller.
    assert a[("lq", "degraded")] >= 5 * a[("lqg", "degraded")], summary
    # And at the paper grade it is smaller too.
    assert a[("lq", "paper")] >= 2 * a[("lqg", "paper")], summary
    assert all(v > 0 for v in a.values()), summary


@pytest.mark.parametrize("grade", ["paper", "degraded"])
def test_every_section_5_statement_holds_with_the_lqg(runs, grade):
    r = runs[("lqg", grade)]
    assert r.status == "ok"
    assert len(r.paper_checks) == 8
    assert not failed(r), {c["id"]: c["measured"] for c in r.paper_checks}
    assert r.sensors.grade == grade and r.sensors.estimator == "kalman"


def test_the_estimate_beats_the_raw_readings_in_steady_running(runs):
    """Over 30-45 s (after the heading change) the paper-grade estimate of the noisy states is
    closer to the truth than the instruments' readings."""
    r = runs[("lqg", "paper")]
    late = r.column("t") >= 30.0
    for c, factor in (("z", 0.7), ("theta", 0.8), ("psi", 0.5)):
        est = r.column(f"{c}_hat")[late] - r.column(c)[late]
        raw = r.column(f"{c}_meas")[late] - r.column(c)[late]
        assert np.sqrt(np.mean(est**2)) < factor * np.sqrt(np.mean(raw**2)), c


def test_process_noise_starts_from_the_model_error_of_the_ideal_tank_test(runs):
    """[kalman] in dusauv_lq.toml: u, q, r are the RMS one-step prediction errors of the
    filter's model along the ideal tank test (5-45 s) as densities; Z, theta and psi about
    twice theirs (their errors are correlated; docs/estimation.md)."""
    ideal = runs["ideal"]
    sc = load_scenario(NOISY)
    servo = build_control([sc], [setup(sc).vehicle], None).controller
    f, ctrl = servo.estimator.groups[0].filter, servo.controller
    x = np.stack([ideal.column(c) for c in STATES], axis=1)
    n = np.stack([ideal.column(f"n{i}") for i in range(1, 5)], axis=1)
    res = prediction_residuals(f, x, applied_input(ctrl, n, x[:, 0]), ideal.column("u_cmd"))
    w = ideal.column("t")[1:] > 5.0
    density = np.sqrt(np.mean(res[w] ** 2, axis=0) / f.dt)
    np.testing.assert_allclose(f.process_std[:3], density[:3], rtol=0.05)
    assert np.all((f.process_std[3:] > 1.5 * density[3:]) & (f.process_std[3:] < 2.5 * density[3:]))


def test_a_dvl_dropout_is_predict_only_bounded_by_3_sigma_and_recovers():
    """Forced losses of bottom lock through the heading change (22-25 s) and in steady running
    (34-38 s): the speed is predicted from the model and the applied input alone, its error
    stays within 3 sigma of the growing predicted covariance, and both return to their
    pre-dropout level after it."""
    windows = [(22.0, 25.0), (34.0, 38.0)]
    r = _variant(NOISY, dropouts=[list(w) for w in windows])
    assert not failed(r)
    t, u, u_hat, sd = (r.column(c) for c in ("t", "u", "u_hat", "u_hat_sd"))
    e = u - u_hat
    for a, b in windows:
        inside = (t >= a - 1e-9) & (t < b - 1e-9)
        assert np.all(np.abs(e[inside]) <= 3 * sd[inside]), (
            a,
            np.abs(e[inside] / sd[inside]).max(),
        )
        assert np.all(np.diff(sd[inside]) > 0)  # predict-only: the covariance only grows
        assert np.ptp(u_hat[inside]) > 0  # and the estimate is propagated, not frozen
        before = (t >= a - 2.0) & (t < a - 1e-9)
        after = (t >= b + 1.0) & (t < b + 3.0)
        assert sd[after].max() <= 1.01 * sd[before].max()
        assert np.sqrt(np.mean(e[after] ** 2)) < 2.0 * np.sqrt(np.mean(e[before] ** 2))
