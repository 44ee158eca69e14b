"""The instrument models (sim/run/instruments.py): statistics against their parameters, update
rates, dropouts, determinism and batch equality, and bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim.errors import InputError
from sim.run.instruments import (
    CHANNELS,
    N_CHANNELS,
    allan_deviation,
    fresh,
    instrument_model,
    instruments_init,
    instruments_step,
    load_sensors,
    reading_std,
)
from tests.conftest import MODELS

SENSORS = MODELS / "sensors.toml"


DT = 0.1


CH = {c: i for i, c in enumerate(CHANNELS)}


# A static vehicle: 0.5 m deep, heading 1 rad, pitched 2 deg, moving at 1 m/s.
TRUTH = np.zeros(N_CHANNELS)


TRUTH[CH["dvl_u"]] = 1.0


TRUTH[CH["depth"]] = 0.5


TRUTH[CH["compass_pitch"]] = math.radians(2.0)


TRUTH[CH["compass_heading"]] = 1.0


TRUTH[CH["accel_z"]] = -9.81


def _model(grade="paper", dropouts=(), **overrides):
    loaded = load_sensors(SENSORS, grade, overrides=overrides)
    return instrument_model(loaded.params, dt_s=DT, dvl_dropouts_s=dropouts)


def _run(model, seeds, samples, truth=TRUTH):
    """Readings, validity and the true bias at each sample, (samples, N, channels)."""
    state = instruments_init(model, seeds)
    truth = np.broadcast_to(truth, (len(seeds), N_CHANNELS))
    out, valid, bias = [], [], []
    for k in range(samples):
        bias.append(state.bias)
        r, v, state = instruments_step(model, truth, state, k * DT)
        out.append(r)
        valid.append(v)
    return np.array(out), np.array(valid), np.array(bias)


@pytest.fixture(scope="module")
def paper_run():
    model = _model("paper")
    return model, *_run(model, [1, 2, 3, 4], 3000)


def test_white_noise_of_every_channel_has_its_stated_deviation(paper_run):
    """Fresh readings minus truth and bias: sample standard deviation within 10% of the
    parameters (white noise, with the quantisation step's q^2/12)."""
    model, readings, valid, bias = paper_run
    err = readings - TRUTH - bias
    h = CH["compass_heading"]
    err[..., h] = (err[..., h] + math.pi) % (2 * math.pi) - math.pi
    expected = reading_std(model)
    for i, name in enumerate(CHANNELS):
        e = err[..., i][valid[..., i]]
        assert e.size > 5000, name
        assert e.std() == pytest.approx(expected[i], rel=0.10), name
        assert abs(e.mean()) < 4 * expected[i] / math.sqrt(e.size) + 1e-12, name
    # The paper grade's numbers: HG1700 ARW over a 0.1 s average, the DVL's ping, the depth
    # sensor with its 1 mm step, the TCM2's heading with its 0.1 deg step.
    assert expected[CH["gyro_q"]] == pytest.approx(3.6361e-5 / math.sqrt(0.1), rel=1e-4)
    assert expected[CH["dvl_u"]] == pytest.approx(math.hypot(0.008, 0.001 / math.sqrt(12)))
    assert expected[CH["depth"]] == pytest.approx(math.hypot(0.005, 0.001 / math.sqrt(12)))


def test_quantisation_puts_readings_on_the_output_grid(paper_run):
    model, readings, valid, _ = paper_run
    for name in ("dvl_u", "depth", "compass_heading", "compass_pitch"):
        i = CH[name]
        q = model.quantum[i]
        steps = readings[..., i][valid[..., i]] / q
        assert np.abs(steps - np.round(steps)).max() < 1e-6, name
    heading = readings[..., CH["compass_heading"]]
    assert heading.min() >= 0.0 and heading.max() < 2 * math.pi


def test_turn_on_biases_have_their_stated_deviation():
    model = _model("paper")
    state = instruments_init(model, list(range(2000)))
    for name, sigma in (("gyro_r", 4.8481e-6), ("accel_x", 9.81e-3)):
        b = state.bias[:, CH[name]]
        assert b.std() == pytest.approx(sigma, rel=0.10), name
    assert np.all(state.bias[:, CH["depth"]] == 0.0)  # tared at the surface
    assert np.all(state.bias[:, CH["dvl_u"]] == 0.0)  # no DVL bias in the model


def test_bias_random_walks_have_the_allan_slope_of_their_parameters():
    """Allan deviation of long static records: white noise falls as tau^-1/2, the bias walk
    K rises as K sqrt(tau/3). The gyro's walk is read with its white noise off (at the paper
    grade it only crosses the ARW after ~800 s); the depth sensor's at the paper grade."""
    gyro = _model("paper", gyro={"noise_density": 0.0})
    readings, _, _ = _run(gyro, list(range(16)), 3000)
    taus = np.array([1.0, 5.0, 25.0])
    adev = allan_deviation(readings[..., CH["gyro_q"]].T - TRUTH[CH["gyro_q"]], DT, taus)
    K = 8.0802e-8
    slope = np.diff(np.log(adev)) / np.diff(np.log(taus))
    assert slope == pytest.approx([0.5, 0.5], abs=0.1)
    assert adev == pytest.approx(K * np.sqrt(taus / 3), rel=0.2)

    depth = _model("paper")
    readings, _, _ = _run(depth, list(range(32)), 8000)
    taus = np.array([1.0, 3.0, 150.0, 300.0])
    adev = allan_deviation(readings[..., CH["depth"]].T - TRUTH[CH["depth"]], DT, taus)
    white = reading_std(depth)[CH["depth"]] * np.sqrt(DT / taus)
    walk = 1.0e-4 * np.sqrt(taus / 3)
    assert adev == pytest.approx(np.sqrt(white**2 + walk**2), rel=0.2)
    slope = np.diff(np.log(adev)) / np.diff(np.log(taus))
    assert slope[0] == pytest.approx(-0.5, abs=0.1)  # white noise
    assert slope[2] == pytest.approx(0.5, abs=0.15)  # the bias walk


def test_update_rates_hold_the_last_reading_and_mark_it_stale(paper_run):
    model, readings, valid, _ = paper_run
    k = np.arange(readings.shape[0])
    dvl, compass, gyro = CH["dvl_u"], CH["compass_heading"], CH["gyro_q"]
    assert np.all(valid[:, :, gyro])  # 100 Hz, averaged over each sample
    np.testing.assert_array_equal(valid[:, 0, CH["depth"]], True)  # 10 Hz
    # TCM2 at 8 Hz: updates at j / 8 s, fresh at 8 of every 10 samples.
    assert valid[:, 0, compass].sum() == pytest.approx(0.8 * k.size, abs=1)
    stale = ~valid[1:, :, compass]
    assert np.all(readings[1:, :, compass][stale] == readings[:-1, :, compass][stale])
    # DVL at 5 Hz: every other sample, less the dropouts.
    assert not valid[1::2, :, dvl].any()
    assert valid[0::2, :, dvl].mean() > 0.95
    assert np.array_equal(fresh(model, 0.0), np.ones(N_CHANNELS, dtype=bool))


def test_dvl_dropouts_forced_and_random():
    model = _model("paper", dropouts=[(2.0, 3.0)], dvl={"dropout_rate_per_s": 0.0})
    _, valid, _ = _run(model, [0], 60)
    dvl = valid[:, 0, CH["dvl_u"]]
    t = np.arange(60) * DT
    assert not dvl[(t >= 2.0 - 1e-9) & (t < 3.0 - 1e-9)].any()
    pings = (np.round(t / DT) % 2 == 0) & ~((t >= 2.0 - 1e-9) & (t < 3.0 - 1e-9))
    assert dvl[pings].all()
    assert np.array_equal(valid[:, 0, CH["dvl_u"]], valid[:, 0, CH["dvl_w"]])
    # Loss of bottom lock: a Markov chain on the pings; 0.5 onsets/s, 1 s mean duration.
    model = _model("paper", dvl={"dropout_rate_per_s": 0.5, "dropout_mean_s": 1.0})
    _, valid, _ = _run(model, list(range(8)), 4000)
    ping = valid[0::2, :, CH["dvl_u"]]
    lost = ~ping[1:]
    p_in, p_out = model.dvl_enter_p, model.dvl_exit_p
    assert lost.mean() == pytest.approx(p_in / (p_in + p_out), rel=0.1)
    runs = np.concatenate(
        [np.diff(np.flatnonzero(np.diff(np.r_[0, col.astype(int), 0])))[::2] for col in lost.T]
    )
    # Geometric in pings: mean 1 / p_out pings, the 1 s mean plus about half a 0.2 s ping.
    assert runs.mean() == pytest.approx(1.0 / p_out, rel=0.15)
    assert runs.mean() * 0.2 == pytest.approx(1.1, rel=0.15)


def test_ideal_grade_reads_the_truth_at_every_sample():
    model = _model("ideal")
    assert model.exact
    truth = TRUTH.copy()
    truth[CH["compass_heading"]] = -2.0  # the compass reports 0..2 pi
    readings, valid, _ = _run(model, [9], 20, truth=truth)
    assert valid.all()
    expect = truth.copy()
    expect[CH["compass_heading"]] += 2 * math.pi
    assert np.array_equal(readings[:, 0], np.broadcast_to(expect, (20, N_CHANNELS)))


def test_deterministic_pure_and_a_batch_equals_single_runs():
    """Vehicle i's readings depend on its seed only: a batch of three equals three single
    runs bit for bit, across chunk boundaries of the random numbers; a step changes nothing
    it is given."""
    model = _model("degraded", dvl={"dropout_rate_per_s": 0.5})
    rng = np.random.default_rng(0)
    truth = TRUTH + 0.01 * rng.standard_normal((700, 3, N_CHANNELS))
    seeds = [11, 12, 13]
    batch = instruments_init(model, seeds)
    singles = [instruments_init(model, [s]) for s in seeds]
    for k in range(700):
        t = k * DT
        again = instruments_step(model, truth[k], batch, t)
        rb, vb, batch_next = instruments_step(model, truth[k], batch, t)
        assert np.array_equal(again[0], rb) and np.array_equal(again[1], vb)
        batch = batch_next
        for i in range(3):
            r, v, singles[i] = instruments_step(model, truth[k, i : i + 1], singles[i], t)
            assert np.array_equal(r[0], rb[i]) and np.array_equal(v[0], vb[i])
    assert not np.array_equal(rb[0], rb[1])


# --- bad input ---------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("overrides", "key", "text"),
    [
        ({"gyro": {"noise_density": -1e-5}}, "sensors.gyro.noise_density", "greater than or equal"),
        ({"dvl": {"rate_hz": 0.0}}, "sensors.dvl.rate_hz", "greater than 0"),
        ({"compass": {"rate_hz": -8.0}}, "sensors.compass.rate_hz", "greater than 0"),
        ({"depth": {"noise_sd": 0.01}}, "sensors.depth.noise_sd", "unknown key"),
        ({"sonar": {"rate_hz": 1.0}}, "sensors.sonar", "unknown key"),
    ],
)
def test_bad_parameters_name_the_key(overrides, key, text):
    with pytest.raises(InputError) as err:
        load_sensors(SENSORS, "paper", overrides=overrides, overrides_source="x.toml")
    assert err.value.key == key and err.value.file == "x.toml"
    assert text in str(err.value) and "\n" not in str(err.value)


def test_bad_sensors_file_names_the_file_and_the_key(tmp_path):
    bad = tmp_path / "sensors.toml"
    bad.write_text(
        SENSORS.read_text().replace("rate_hz = { value = 5.0", "rate_hz = { value = 0.0")
    )
    with pytest.raises(InputError) as err:
        load_sensors(bad, "paper")
    assert err.value.file == str(bad) and err.value.key == "dvl.rate_hz"
    with pytest.raises(InputError) as err:
        load_sensors(SENSORS, "consumer", overrides_source="x.toml")
    assert err.value.key == "sensors.grade" and "degraded, ideal, navigation, paper" in str(
        err.value
    )


def _calibrated_readings(grade: str, seeds, steps: int = 50, **overrides):
    params = load_sensors(SENSORS, grade, overrides=overrides or None).params
    model = instrument_model(params, dt_s=DT)
    state = instruments_init(model, seeds)
    out = []
    for k in range(steps):
        truth = np.tile(TRUTH, (len(seeds), 1))
        readings, _, state = instruments_step(model, truth, state, round(k * DT, 9))
        out.append(readings)
    return model, state, np.array(out)


def test_calibration_residuals_are_off_in_the_grades_that_predate_them():
    """The paper, degraded and ideal grades draw no calibration residuals (their readings are
    what they always were); the navigation grade draws them, from a stream of their own, so
    its noise is the paper grade's."""
    for grade in ("paper", "degraded", "ideal"):
        model = instrument_model(load_sensors(SENSORS, grade).params, dt_s=DT)
        assert not model.calibrated and instruments_init(model, [0]).calibration is None
    paper = instrument_model(load_sensors(SENSORS, "paper").params, dt_s=DT)
    nav = instrument_model(load_sensors(SENSORS, "navigation").params, dt_s=DT)
    assert nav.calibrated
    assert np.array_equal(nav.noise_std, paper.noise_std)
    s_paper, s_nav = instruments_init(paper, [3]), instruments_init(nav, [3])
    assert np.array_equal(s_nav.draws, s_paper.draws)  # the noise: the same numbers
    assert s_nav.calibration is not None and s_nav.calibration.shape == (1, 3)


def test_calibration_residuals_scale_rotate_and_offset_the_readings():
    """The DVL reads (1 + k) C_z(delta)^T v plus its offset, the compass psi + b, each drawn
    once per run at its sigma (1000 vehicles); a set scale error adds to the draw."""
    seeds = list(range(1000))
    params = load_sensors(SENSORS, "navigation").params
    model = instrument_model(params, dt_s=DT)
    cal = instruments_init(model, seeds).calibration
    np.testing.assert_allclose(np.std(cal, axis=0), [0.004, 0.008727, 0.017453], rtol=0.06)
    exact = load_sensors(
        SENSORS,
        "ideal",
        overrides={
            "dvl": {"scale_error": 0.03, "misalignment_sigma": 0.01},
            "compass": {"heading_bias_sigma": 0.02},
        },
    ).params
    model = instrument_model(exact, dt_s=DT)
    state = instruments_init(model, [0, 1])
    k, delta, b = state.calibration.T
    assert np.all(k == 0.03) and np.all(delta != 0.0) and np.all(b != 0.0)
    truth = np.tile(TRUTH, (2, 1))
    readings, _, _ = instruments_step(model, truth, state, 0.0)
    u, v = TRUTH[CH["dvl_u"]], TRUTH[CH["dvl_v"]]
    np.testing.assert_allclose(
        readings[:, CH["dvl_u"]], 1.03 * (np.cos(delta) * u + np.sin(delta) * v), rtol=1e-12
    )
    np.testing.assert_allclose(
        readings[:, CH["dvl_v"]], 1.03 * (-np.sin(delta) * u + np.cos(delta) * v), rtol=1e-12
    )
    np.testing.assert_allclose(readings[:, CH["compass_heading"]], TRUTH[CH["compass_heading"]] + b)
    _, s, _ = _calibrated_readings("navigation", list(range(400)), steps=1)
    np.testing.assert_allclose(np.std(s.bias[:, CH["dvl_u"]]), 0.002, rtol=0.1)
