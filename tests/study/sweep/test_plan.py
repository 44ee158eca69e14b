"""Sweeps (docs/sweeps.md): the schema's bad input, the sampling, where an input lands, the
statistics, and the table: identical across executors, worker counts, chunk sizes and an
interrupted-then-resumed sweep; a worst case rerun alone reproduces its row.

The runs are a 4 s tank test (4 runs, about 0.2 s each with the Python force law)."""

from __future__ import annotations

import math
import os
import shlex
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from sim.api import load_scenario, run_scenario, sweep, sweep_plan
from sim.cli import main
from sim.errors import InputError
from sim.outputs.sweep_files import CHUNKS_DIR
from sim.outputs.toml_text import dumps
from sim.run.control import load_controller_config
from sim.run.perturbed import design_vehicle, plant_scenario
from sim.run.setup import initial_state, load_vehicle_for
from sim.study.sweep.axes import PMM_SECTIONS
from sim.study.sweep.chunks import run_outputs
from sim.study.sweep.drive import SweepInterrupted
from sim.study.sweep.stats import related_inputs, wilson_interval

from .conftest import ROOT, SCENARIOS

SHORT_BASE = f"""
extends = "{SCENARIOS / "tank_test.toml"}"
name = "short"
commands = [{{ t_s = 0.0, speed_mps = 1.0, depth_m = 0.5, heading_deg = 60.0 }}]

[checks]
surface_m = -0.2
surface_from_s = 2.0

[run]
duration_s = 4.0

[[paper_checks]]
id = "speed_at_4s"
statement = "speed within 0.5 m/s of 1 m/s at 4 s"
kind = "error_at"
signal = "speed"
t_s = 4.0
limit = 0.5

[[paper_checks]]
id = "heading_hold"
statement = "heading within 12 deg of 60 deg over 3-4 s"
kind = "max_error"
signal = "heading"
window_s = [3.0, 4.0]
limit = 12.0
"""

SWEEP = """
schema = "auvsim.sweep/1"
name = "mc"
base = "short.toml"
[sampling]
method = "lhs"
n = 4
seed = 3
[pmm]
dist = "uniform"
spread = 0.1
mode = "relative"
[coefficients.rigid_body.y_G]
dist = "normal"
sd = 0.0005
mode = "absolute"
[initial.psi_deg]
dist = "uniform"
spread = 8.0
mode = "absolute"
"""


def _write(folder: Path, name: str, text: str) -> Path:
    path = folder / name
    path.write_text(text, encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("sweep")
    _write(folder, "short.toml", SHORT_BASE)
    _write(folder, "mc.toml", SWEEP)
    return folder


@pytest.fixture(scope="module")
def reference(files):
    """The sweep in this process, one chunk, written out: (out dir, table)."""
    out = files / "ref"
    table = sweep(files / "mc.toml", out=out, workers=1, chunk_size=4)
    return out, table


# --- small pieces ---------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("passed", "runs", "lo", "hi"),
    [
        (8, 10, 0.4902, 0.9433),
        (0, 10, 0.0, 0.2775),
        (10, 10, 0.7225, 1.0),
        (50, 100, 0.4038, 0.5962),
    ],
)
def test_wilson_interval_against_known_values(passed, runs, lo, hi):
    # Wilson (1927): (p + z^2/2n +- z sqrt(p(1-p)/n + z^2/4n^2)) / (1 + z^2/n), z = 1.95996.
    got = wilson_interval(passed, runs)
    assert got == pytest.approx((lo, hi), abs=1e-4)
    z = 1.959963984540054
    p = passed / runs
    centre = (p + z * z / (2 * runs)) / (1 + z * z / runs)
    half = z * math.sqrt(p * (1 - p) / runs + z * z / (4 * runs * runs)) / (1 + z * z / runs)
    assert got == pytest.approx((centre - half, centre + half), abs=1e-12)


def test_related_inputs_rank_the_driving_input_first():
    rng = np.random.default_rng(0)
    a, b, c = rng.random(50), rng.random(50), np.full(50, 0.3)
    value = np.exp(3 * b) + 0.01 * a  # monotone in b: rho near 1
    ranked = related_inputs({"input.a": a, "input.b": b, "input.c": c}, value)
    assert ranked[0]["input"] == "input.b" and ranked[0]["spearman_rho"] > 0.99
    assert "input.c" not in [r["input"] for r in ranked]  # a constant input has no rank


def test_toml_text_reads_back_to_the_same_values():
    import tomllib

    data = {
        "name": "x_00001",
        "extends": "../a b.toml",
        "vehicle": {"perturbations": {"damping": {"Z_w": -0.1 * 1.1, "M_q": 1e-05}}},
        "initial": {"psi_deg": 76.12345678901234},
        "surface": {"emergence": True},
        "run": {"seed": 3},
        "Q": {"u": {"value": 400.0, "unit": "(m/s)^-2", "source": 'a "quoted" source'}},
    }
    assert tomllib.loads(dumps(data, inline=("value", "unit", "source"))) == data


# --- sampling and where the inputs land ---------------------------------------------------
def _plan(folder: Path, text: str):
    return sweep_plan(_write(folder, "plan.toml", text))


def _sampling(method: str, n: int | None, axes: str, extra: str = "") -> str:
    size = "" if n is None else f"n = {n}\n"
    return (
        f'schema = "auvsim.sweep/1"\nbase = "short.toml"\n'
        f'[sampling]\nmethod = "{method}"\n{size}seed = 7\n{extra}\n{axes}'
    )


_THREE = """
[initial.x_m]
dist = "uniform"
spread = 0.5
mode = "absolute"
[initial.y_m]
dist = "uniform"
low = -0.2
high = 0.3
mode = "absolute"
[controller.R.uT]
dist = "loguniform"
low = 0.1
high = 10.0
mode = "scale"
"""


def test_latin_hypercube_puts_one_run_in_each_stratum_of_each_axis(files):
    plan = _plan(files, _sampling("lhs", 16, _THREE))
    assert plan.unit.shape == (16, 3)
    for j in range(3):
        strata = np.floor(plan.unit[:, j] * 16).astype(int)
        assert sorted(strata) == list(range(16))
    # The axes map the strata onto their supports: x_m in [-0.5, 0.5] m about the base's 0,
    # y_m in [-0.2, 0.3] m, R = 1 x [0.1, 10] log-uniform (one run per decade-fraction).
    x = np.array(plan.inputs["input.initial.x_m"])
    assert x.min() >= -0.5 and x.max() <= 0.5 and x.max() - x.min() > 0.8
    r = np.log10(plan.inputs["input.controller.R.uT"])
    assert sorted(np.floor((r + 1) / 2 * 16).astype(int)) == list(range(16))


def test_sobol_points_fill_every_elementary_square(files):
    plan = _plan(files, _sampling("sobol", 16, _THREE))
    u = plan.unit[:, :2]
    assert np.all((u >= 0) & (u < 1))
    # A base-2 (0, m, 2)-net: each of the 4 x 4 squares and 16 strips holds exactly one point.
    cells = np.floor(u * 4).astype(int)
    assert sorted(map(tuple, cells)) == [(i, j) for i in range(4) for j in range(4)]
    assert sorted(np.floor(u[:, 0] * 16).astype(int)) == list(range(16))


def test_a_grid_takes_every_level_of_every_axis(files):
    axes = """
[initial.x_m]
dist = "uniform"
spread = 0.5
mode = "absolute"
[surface.emergence]
values = [false, true]
[coefficients.damping.Z_w]
dist = "normal"
sd = 0.1
mode = "relative"
levels = 2
"""
    plan = _plan(files, _sampling("grid", None, axes, "levels = 3"))
    assert plan.n == 3 * 2 * 2
    assert sorted(set(plan.inputs["input.initial.x_m"])) == [-0.5, 0.0, 0.5]
    assert sorted(set(plan.inputs["input.surface.emergence"])) == [False, True]
    # A normal axis's ends are its truncation, 3 sd: Z_w (1 +- 0.3).
    z_w = -0.0899944
    got = sorted(set(plan.inputs["input.damping.Z_w"]))
    assert got == pytest.approx([z_w * 1.3, z_w * 0.7])
    combos = set(zip(*(plan.inputs[k] for k in plan.inputs), strict=True))
    assert len(combos) == plan.n


def test_random_sampling_is_seeded_and_normal_draws_are_truncated(files):
    axes = '[initial.psi_deg]\ndist = "normal"\nsd = 2.0\nmode = "absolute"\n'
    a = _plan(files, _sampling("random", 200, axes))
    b = _plan(files, _sampling("random", 200, axes))
    psi = np.array(a.inputs["input.initial.psi_deg"])
    assert np.array_equal(psi, b.inputs["input.initial.psi_deg"])
    assert np.all(np.abs(psi - 75.4) <= 6.0 + 1e-9)  # Table 1's 75.4 deg +- 3 sd
    assert np.std(psi) == pytest.approx(2.0, rel=0.2)


def test_every_pmm_coefficient_is_an_axis_and_thrust_is_not(files):
    plan = _plan(
        files, _sampling("random", 2, '[pmm]\ndist = "uniform"\nspread = 0.1\nmode = "relative"')
    )
    vehicle = load_vehicle_for(load_scenario(files / "short.toml")).params
    expected = {
        f"{s}.{k}" for s in PMM_SECTIONS for k, v in getattr(vehicle, s).model_dump().items() if v
    }
    assert {a.name for a in plan.axes} == expected  # the zero ones (Y_pdot, N_pdot, K_p) stay 0
    assert len(expected) == 12 + 25


def test_a_perturbation_by_name_lands_in_the_simulated_vehicle_only(files):
    axes = """
[coefficients.damping.Z_w]
values = [-0.2]
[coefficients.rigid_body.y_G]
values = [0.004]
[initial.psi_deg]
values = [70.0]
[controller.R.uT]
values = [2.5]
"""
    sc = _plan(files, _sampling("grid", None, axes)).scenario(0)
    plant_vehicle = load_vehicle_for(plant_scenario(sc))
    plant = plant_vehicle.params
    assert plant.damping.Z_w == -0.2 and plant.rigid_body.y_G == 0.004
    # The controller keeps the nominal design: Z_w of the file, y_G of the roll bias.
    nominal = design_vehicle(sc).params
    assert nominal.damping.Z_w == -0.0899944
    assert nominal.rigid_body.y_G == pytest.approx(0.02 * math.tan(math.radians(8.4)))
    assert load_controller_config(sc).config.R.uT == 2.5
    assert math.degrees(initial_state(sc, plant_vehicle)[0][5]) == pytest.approx(70.0)
    # controller_model = "perturbed": the controller is designed for the perturbed vehicle.
    text = _sampling("grid", None, axes).replace(
        "[sampling]", 'controller_model = "perturbed"\n[sampling]'
    )
    assert design_vehicle(_plan(files, text).scenario(0)) is None


# --- bad input ------------------------------------------------------------------------------
_BAD = [
    (
        "[coefficients.damping.Z_ww]\nvalues = [1.0]",
        "coefficients.damping.Z_ww",
        "unknown coefficient",
    ),
    ("[coefficients.wings.X]\nvalues = [1.0]", "coefficients.wings", "unknown coefficient section"),
    (
        '[coefficients.rigid_body.m]\ndist = "uniform"\nspread = 1.0\nmode = "relative"',
        "coefficients.rigid_body.m",
        "non-positive",
    ),
    (
        '[coefficients.rigid_body.I_x]\ndist = "normal"\nsd = 0.4\nmode = "relative"',
        "coefficients.rigid_body.I_x",
        "non-positive",
    ),
    (
        '[coefficients.added_mass.X_udot]\ndist = "uniform"\nlow = 0.0\nhigh = 0.1\nmode = "set"',
        "coefficients.added_mass.X_udot",
        "effective mass",
    ),
    ("[initial.psi_deg]\nvalues = []", "initial.psi_deg", "empty axis"),
    (
        '[initial.psi_deg]\ndist = "uniform"\nlow = 1.0\nhigh = 1.0\nmode = "absolute"',
        "initial.psi_deg",
        "empty axis",
    ),
    ('[initial.psi_deg]\ndist = "uniform"\nspread = 1.0', "initial.psi_deg", "mode"),
    ('[initial.psi_deg]\nspread = 1.0\nmode = "absolute"', "initial.psi_deg", "dist"),
    (
        '[initial.x_m]\ndist = "uniform"\nspread = 1.0\nmode = "relative"',
        "initial.x_m.mode",
        "base value is 0",
    ),
    (
        '[controller.R.uT]\ndist = "normal"\nsd = 2.0\nmode = "absolute"',
        "controller.R.uT",
        "non-positive",
    ),
    ("[surface.emergence]\nvalues = [1.0]", "surface", "switch"),
    ("[initial.heave]\nvalues = [1.0]", "initial.heave", "unknown key"),
]


@pytest.mark.parametrize(("axes", "key", "needle"), _BAD, ids=[b[1] for b in _BAD])
def test_bad_axes_exit_2_naming_the_key(files, capsys, axes, key, needle):
    path = _write(files, "bad.toml", _sampling("random", 4, axes))
    out = files / "bad_out"
    assert main(["sweep", str(path), "--out", str(out), "--workers", "1"]) == 2
    err = capsys.readouterr().err.strip()
    assert f"bad.toml: {key}" in err and needle in err, err
    assert len(err.splitlines()) == 1
    assert not out.exists()


@pytest.mark.parametrize(
    ("method", "n", "key", "needle"),
    [
        ("random", 0, "sampling.n", "greater than or equal to 1"),
        ("lhs", None, "sampling", "needs 'n'"),
        ("grid", 4, "sampling", "remove 'n'"),
        ("sobol", 12, "sampling", "powers of two"),
    ],
)
def test_bad_sampling_exits_2_naming_the_key(files, capsys, method, n, key, needle):
    path = _write(files, "bad.toml", _sampling(method, n, "[initial.psi_deg]\nvalues = [1.0]"))
    assert main(["sweep", str(path), "--out", str(files / "bad_out")]) == 2
    err = capsys.readouterr().err
    assert f"bad.toml: {key}" in err and needle in err, err


def test_a_dask_address_that_does_not_answer_is_bad_input(files, capsys):
    with socket.socket() as s:  # a port that nothing listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    t0 = time.monotonic()
    code = main(
        [
            "sweep",
            str(files / "mc.toml"),
            "--out",
            str(files / "no_dask"),
            "--dask",
            f"tcp://127.0.0.1:{port}",
            "--dask-timeout",
            "1",
        ]
    )
    assert code == 2
    err = capsys.readouterr().err
    assert "--dask: no Dask scheduler answered at" in err and "within 1 s" in err
    assert time.monotonic() - t0 < 60  # a bound on a hang, not a performance assertion
    assert not (files / "no_dask").exists()


# --- running --------------------------------------------------------------------------------
def test_the_table_has_a_row_per_run_with_its_inputs_and_outputs(reference):
    out, table = reference
    assert table.column("run").to_pylist() == [0, 1, 2, 3]
    names = table.column_names
    assert "input.damping.Z_w" in names and "input.rigid_body.y_G" in names
    for col in (
        "check.speed_at_4s.measured",
        "check.speed_at_4s.pass",
        "check.heading_hold.margin",
        "clearance.basin_floor.min_m",
        "clearance.basin_wall_west.min_m",
        "clearance.water_surface.min_m",
        "contacts",
        "saturated_s",
        "status",
    ):
        assert col in names
    assert table.column("status").to_pylist() == ["ok"] * 4
    assert "wall_time_s" not in names  # the table holds no wall times: it is reproducible
    assert pq.read_table(out / "results.parquet").equals(table)


def test_summary_figures_and_worst_cases(reference):
    import json

    out, table = reference
    summary = json.loads((out / "summary.json").read_text())
    by_id = {c["id"]: c for c in summary["checks"]}
    # The start heading decides the heading check: two of four runs fail it, and the
    # heading error rises with the start heading (rank correlation 1; with 4 runs and 39
    # inputs others reach |rho| = 1 by chance too, so it need not be listed first).
    heading = by_id["heading_hold"]
    assert heading["passed"] == 2
    rhos = [abs(r["spearman_rho"]) for r in heading["related_inputs"]]
    assert rhos == sorted(rhos, reverse=True) and rhos[0] == pytest.approx(1.0)
    psi = np.array(table.column("input.initial.psi_deg").to_pylist())
    err = np.array(table.column("check.heading_hold.measured").to_pylist())
    assert np.array_equal(np.argsort(psi), np.argsort(err))
    assert (out / "figures" / "scatter_heading_hold.png").is_file()
    # The surface margin (-0.2 m: at most 0.2 m of hull out of the water from 2 s) and the
    # paper checks, each with its pass rate and Wilson interval.
    assert set(by_id) >= {"speed_at_4s", "heading_hold", "clearance.water_surface"}
    for c in summary["checks"]:
        passed = c["passed"]
        assert c["wilson95"] == pytest.approx(list(wilson_interval(passed, 4)))
        assert c["pass_rate"] == passed / 4
    assert summary["clearance"]["basin_floor"]["runs"] == 4
    assert summary["clearance"]["basin_floor"]["min"] == pytest.approx(
        min(table.column("clearance.basin_floor.min_m").to_pylist())
    )
    assert (out / "figures" / "clearance_histograms.png").stat().st_size > 1000
    assert summary["worst"] and all(Path(w["scenario_file"]).is_file() for w in summary["worst"])


def test_a_worst_case_reruns_alone_to_its_row(reference, capsys):
    import json

    out, table = reference
    summary = json.loads((out / "summary.json").read_text())
    worst = summary["worst"][0]
    row = table.to_pylist()[worst["run"]]
    result = run_scenario(load_scenario(worst["scenario_file"]))
    for key, value in run_outputs(result).items():
        assert row[key] == value or (value != value and row[key] != row[key]), key
    # The printed command is `auvsim run FILE --out DIR`; it runs as written.
    words = shlex.split(worst["command"])
    assert words[:2] == ["auvsim", "run"]
    assert main([*words[1:], "--no-rrd"]) == 0
    capsys.readouterr()
    # The run simulated the perturbed vehicle (its summary lists the values used).
    values = json.loads((Path(words[4]) / "summary.json").read_text())["parameters"]["values"]
    assert values["damping"]["Z_w"] == row["input.damping.Z_w"] != -0.0899944
    assert values["rigid_body"]["y_G"] == row["input.rigid_body.y_G"]


def test_identical_tables_across_workers_chunk_sizes_and_a_dask_cluster(files, reference):
    from distributed import LocalCluster

    _, table = reference
    pool = sweep(files / "mc.toml", workers=2, chunk_size=1)
    assert pool.equals(table)
    with LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=None,
    ) as cluster:
        out = files / "dask"
        dask = sweep(files / "mc.toml", out=out, dask=cluster.scheduler_address, chunk_size=3)
    assert dask.equals(table)
    ref_bytes = (files / "ref" / "results.parquet").read_bytes()
    assert (out / "results.parquet").read_bytes() == ref_bytes


def test_interrupt_then_resume_gives_the_same_table(files, reference):
    _, table = reference
    out = files / "interrupted"

    def stop_after_two(done, total):
        if done >= 2:
            raise KeyboardInterrupt

    with pytest.raises(SweepInterrupted) as info:
        sweep(files / "mc.toml", out=out, workers=1, chunk_size=1, progress=stop_after_two)
    assert (info.value.done, info.value.total) == (2, 4)
    assert len(list((out / CHUNKS_DIR).glob("*.parquet"))) == 2
    assert not (out / "results.parquet").exists()
    # Without --resume the kept runs are not silently dropped.
    with pytest.raises(InputError, match="--resume"):
        sweep(files / "mc.toml", out=out, workers=1)
    seen = []
    resumed = sweep(
        files / "mc.toml", out=out, workers=1, resume=True, progress=lambda d, t: seen.append(d)
    )
    assert seen[0] == 2  # it starts from the two kept runs
    assert resumed.equals(table)
    assert (out / "results.parquet").read_bytes() == (
        files / "ref" / "results.parquet"
    ).read_bytes()
    assert not (out / CHUNKS_DIR).exists()


def test_ctrl_c_on_the_command_line_keeps_the_finished_chunks(files, reference):
    _, table = reference
    out = files / "sigint"
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    cmd = [
        sys.executable,
        "-m",
        "sim.cli",
        "sweep",
        str(files / "mc.toml"),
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
        while not list((out / CHUNKS_DIR).glob("*.parquet")) and proc.poll() is None:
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
    kept = list((out / CHUNKS_DIR).glob("*.parquet"))
    # At least the chunk seen before the interrupt (the rest may have finished meanwhile:
    # the runs are short); resuming completes the same table.
    assert 1 <= len(kept) <= 4
    assert sweep(files / "mc.toml", out=out, workers=1, resume=True).equals(table)


def test_resume_refuses_another_sweep(files, reference):
    other = _write(files, "other.toml", SWEEP.replace("seed = 3", "seed = 4"))
    with pytest.raises(InputError, match="holds another sweep"):
        sweep(other, out=files / "ref", workers=1, resume=True)


def test_a_diverging_run_is_a_row_and_the_sweep_goes_on(files):
    # M_q > 0 is pitch anti-damping: the second run's pitch rate blows up within 2 s.
    text = _sampling("grid", None, "[coefficients.damping.M_q]\nvalues = [-0.0159773, 1.0]")
    cols = sweep(_write(files, "diverge.toml", text), workers=1, as_numpy=True)
    assert list(cols["status"]) == ["ok", "diverged"]
    assert "diverged" in cols["message"][1]
    assert cols["t_end_s"][1] < 2.0 and cols["t_end_s"][0] == 4.0
    # The diverged run never reached the 4 s statements: no value, failed.
    assert np.isnan(cols["check.speed_at_4s.measured"][1]) and not cols["check.speed_at_4s.pass"][1]
    assert cols["check.speed_at_4s.pass"][0]


def test_run_scenario_overrides_make_a_variant(files):
    sc = load_scenario(files / "short.toml")
    over = {"run": {"duration_s": 1.0}, "checks": {"surface_from_s": 0.5}, "paper_checks": []}
    result = run_scenario(sc, overrides=over)
    assert result.table.shape[0] == 11
    with pytest.raises(InputError, match=r"run\.duration_s"):
        run_scenario(sc, overrides={"run": {"duration_s": "long"}})
