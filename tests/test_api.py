"""The public API (sim/api.py): `load_scenario` by the real path with errors naming the path
given, `run_file` as `auvsim run` does it, `export_mjcf`'s scene in plain MuJoCo equals the
run, `run_scenario` with overrides makes a variant, a sweep's resume needs its directory."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from sim.api import export_mjcf, load_scenario, read_trajectory, run_file, run_scenario, sweep
from sim.dynamics.kinematics import wrap_angle
from sim.errors import InputError
from sim.run.result import STATE_COLUMNS
from sim.world import frames
from tests.conftest import SCENARIOS, scenario_with


def _states(result) -> np.ndarray:
    return np.column_stack([result.column(c) for c in STATE_COLUMNS])


def _state_error(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    err = a - b
    err[:, 3:6] = wrap_angle(err[:, 3:6])
    return np.abs(err)


def test_exported_mjcf_in_plain_mujoco_equals_the_run(tmp_path):
    """`auvsim export-mjcf`: the scene file, loaded and stepped by plain `mujoco.mj_step` from
    its keyframe `initial` under the scenario's open-loop schedule, equals auvsim's run to
    1e-10 in every state."""
    path = SCENARIOS / "open_loop_manoeuvre.toml"
    scenario = scenario_with(path)
    result = run_scenario(scenario)
    xml = export_mjcf(scenario, tmp_path / "scene.xml")
    model = mujoco.MjModel.from_xml_path(str(xml))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("initial").id)
    steps = scenario.open_loop.steps
    run = scenario.run
    rows = []
    for k in range(run.samples + 1):
        t = k * run.control_dt_s
        rows.append(frames.eta_from_qpos(data.qpos[:7]).tolist())
        rows[-1] += frames.nu_from_qvel(data.qvel[:6], _R(data)).tolist()
        if k == run.samples:
            break
        current = [s for s in steps if s.t_s <= t + 1e-9][-1]
        data.ctrl[:] = current.n_rps
        for _ in range(run.substeps):
            mujoco.mj_step(model, data)
    err = _state_error(np.array(rows), _states(result))
    assert err.max() < 1e-10, err.max(axis=0)
    assert np.ptp(result.column("psi")) > 0.2  # a manoeuvre, not a straight line


def _R(data: mujoco.MjData) -> np.ndarray:
    R = np.empty(9)
    mujoco.mju_quat2Mat(R, data.qpos[3:7] / np.linalg.norm(data.qpos[3:7]))
    return R.reshape(3, 3)


def test_run_scenario_overrides_make_a_variant(sweep_dir):
    sc = load_scenario(sweep_dir / "short.toml")
    over = {"run": {"duration_s": 1.0}, "checks": {"surface_from_s": 0.5}, "paper_checks": []}
    result = run_scenario(sc, overrides=over)
    assert result.table.shape[0] == 11
    with pytest.raises(InputError, match=r"run\.duration_s"):
        run_scenario(sc, overrides={"run": {"duration_s": "long"}})


def test_load_scenario_reads_the_real_path_and_errors_name_the_path_given(tmp_path):
    (tmp_path / "link.toml").symlink_to(SCENARIOS / "tank_test.toml")
    sc = load_scenario(tmp_path / "link.toml")
    assert sc.path == str((SCENARIOS / "tank_test.toml").resolve())
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "bad"\n[run]\nduration_s = 1.0\nspeed = 3\n')
    (tmp_path / "bad_link.toml").symlink_to(bad)
    with pytest.raises(InputError) as info:
        load_scenario(tmp_path / "bad_link.toml")
    assert info.value.file == str(tmp_path / "bad_link.toml") and info.value.key == "run.speed"


def test_run_file_checks_the_target_runs_and_writes(tmp_path):
    path = tmp_path / "short.toml"
    path.write_text(
        f'extends = "{SCENARIOS / "open_loop_cruise.toml"}"\nname = "short"\n'
        "[run]\nduration_s = 1.0\n"
    )
    result = run_file(path, tmp_path / "out", recording=False)
    assert result.status == "ok" and result.table.shape[0] == 11
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == [
        "summary.json",
        "trajectory.csv",
    ]
    np.testing.assert_allclose(
        read_trajectory(tmp_path / "out" / "trajectory.csv")["z"], result.column("z"), rtol=1e-11
    )
    (tmp_path / "taken").write_text("mine")
    with pytest.raises(InputError, match="--out: exists and is not a directory"):
        run_file(path, tmp_path / "taken")
    assert run_file(path).table.shape[0] == 11  # without a directory: run, nothing written


def test_a_resume_needs_a_directory(sweep_dir):
    with pytest.raises(InputError, match=r"--resume: needs the output directory \(--out\)"):
        sweep(sweep_dir / "mc.toml", resume=True, workers=1)
