"""Pictures of the vehicle (sim/envs/render.py) through MuJoCo's offscreen renderer. MuJoCo
picks its OpenGL backend from MUJOCO_GL when it is first imported, so each case runs in a
fresh Python: with no backend (`disabled`) the env refuses `render_mode="rgb_array"` with
one line naming `render_mode`; with EGL, where this machine has it, it draws the hull where
the vehicle is and passes Gymnasium's checker with its render checks, else it says so in
that same line."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

SCRIPT = """
import json, sys, warnings
import gymnasium, numpy as np
import sim.envs
from gymnasium.utils.env_checker import check_env
from sim.errors import InputError
from sim.run.scenario import load_scenario, with_overrides

sc = with_overrides(load_scenario("scenarios/tank_test.toml"), {"run": {"duration_s": 1.0}})
try:
    env = gymnasium.make("auvsim/Scenario-v0", scenario=sc, render_mode="rgb_array")
except InputError as exc:
    print(json.dumps({"key": exc.key, "error": str(exc)}))
    sys.exit(0)
env.reset(seed=0)
first = env.render()
for _ in range(8):
    env.step(np.full(4, 5.2))
later = env.render()
with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    check_env(env.unwrapped)
print(json.dumps({
    "shape": list(first.shape), "dtype": str(first.dtype), "std": float(first.std()),
    "changed": float((first != later).mean()),
}))
"""


def _render(backend: str) -> dict:
    env = {**os.environ, "MUJOCO_GL": backend}
    done = subprocess.run(
        [sys.executable, "-c", SCRIPT], cwd=ROOT, env=env, capture_output=True, text=True,
        timeout=300,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


def _refused(out: dict, backend: str) -> None:
    assert out["key"] == "render_mode"
    assert f"MUJOCO_GL = {backend}" in out["error"] and "MUJOCO_GL=egl" in out["error"]
    assert "\n" not in out["error"]


def test_without_an_opengl_backend_rgb_array_is_refused_in_one_line():
    _refused(_render("disabled"), "disabled")


def test_with_egl_it_draws_the_vehicle_or_says_why_not():
    out = _render("egl")
    if "error" in out:  # no EGL on this machine: the same clear refusal
        _refused(out, "egl")
        return
    assert out["shape"] == [480, 640, 3] and out["dtype"] == "uint8"
    assert out["std"] > 5.0  # a picture, not a blank
    assert out["changed"] > 0.001  # the vehicle moved (and rolled under full thrust)


# The chase camera: each vehicle drawn, then drawn again with its geoms transparent; the
# pixels that differ are the vehicle's.
CHASE = """
import json, sys
import gymnasium, numpy as np
import sim.envs
from sim.errors import InputError
from sim.run.scenario import load_scenario, with_overrides
from sim.world.vehicle_model import vehicle_body

out = {}
for name, path in [("dusauv", "scenarios/tasks/depth_hold.toml"),
                   ("heavy", "scenarios/bluerov2_station_keeping_rl.toml")]:
    sc = with_overrides(load_scenario(path), {"run": {"duration_s": 1.0}})
    try:
        env = gymnasium.make("auvsim/Scenario-v0", scenario=sc, render_mode="rgb_array")
    except InputError as exc:
        print(json.dumps({"key": exc.key, "error": str(exc)}))
        sys.exit(0)
    env.reset(seed=0)
    for _ in range(3):
        env.step(np.zeros(env.action_space.shape, dtype=np.float32))
    camera = env.unwrapped.camera
    model = camera.model
    picture = env.render()
    mine = np.flatnonzero(model.geom_bodyid == vehicle_body(model))
    rgba = model.geom_rgba[mine].copy()
    model.geom_rgba[mine, 3] = 0.0  # the same scene without the vehicle
    background = env.render()
    model.geom_rgba[mine] = rgba
    hull = np.abs(picture.astype(int) - background.astype(int)).sum(axis=2) > 0
    rows, cols = np.nonzero(hull)
    out[name] = {
        "fraction": float(hull.mean()),
        "centre": [float(cols.mean() / hull.shape[1]), float(rows.mean() / hull.shape[0])],
        "length_m": camera.hull_length_m,
        "distance_m": float(camera.camera.distance),
    }
    env.close()
print(json.dumps(out))
"""


def test_the_chase_camera_fills_the_picture_with_the_hull():
    """The camera stands a hull length behind the stern (1.5 of the vehicle's lengths from
    its centre) looking at it: the hull covers a fair fraction of the pixels (6.2% for the
    DUSAUV, 9.0% for the BlueROV2 Heavy; the old 4 m camera left the Heavy a blob), centred
    across the picture."""
    done = _python(CHASE, MUJOCO_GL="egl")
    assert done.returncode == 0, done.stderr[-2000:]
    out = json.loads(done.stdout.strip().splitlines()[-1])
    if "error" in out:  # no EGL on this machine: the clear refusal
        _refused(out, "egl")
        return
    for name, low in (("dusauv", 0.05), ("heavy", 0.07)):
        seen = out[name]
        assert seen["fraction"] > low, (name, seen)
        assert abs(seen["centre"][0] - 0.5) < 0.05 and abs(seen["centre"][1] - 0.5) < 0.15
        assert seen["distance_m"] == 1.5 * seen["length_m"]
    assert out["dusauv"]["length_m"] == pytest.approx(2.67, abs=0.01)


TWICE = """
import json, sys
import gymnasium
import sim.envs
from sim.errors import InputError
from sim.run.scenario import load_scenario, with_overrides

sc = with_overrides(load_scenario("scenarios/tank_test.toml"), {"run": {"duration_s": 1.0}})
said = []
for _ in range(3):
    try:
        gymnasium.make("auvsim/Scenario-v0", scenario=sc, render_mode="rgb_array")
        said.append({"made": True})
    except InputError as exc:
        said.append({"key": exc.key, "error": str(exc)})
env = gymnasium.make("auvsim/Scenario-v0", scenario=sc)
obs, _ = env.reset(seed=0)
said.append({"stepped": bool(env.step(env.action_space.sample())[0].shape == obs.shape)})
print(json.dumps(said))
"""


def _python(script: str, **env: str | None) -> subprocess.CompletedProcess:
    environment = {k: v for k, v in os.environ.items() if k not in env}
    environment.update({k: v for k, v in env.items() if v is not None})
    return subprocess.run(
        [sys.executable, "-c", script], cwd=ROOT, env=environment, capture_output=True,
        text=True, timeout=300,
    )  # fmt: skip


def test_a_failed_opengl_context_is_refused_again_without_aborting():
    """glfw without a display fails once, and MuJoCo aborts the interpreter (SIGABRT) when
    asked a second time: every later rgb_array env is refused with the first one's line,
    and the process goes on (an env without rendering still runs)."""
    done = _python(TWICE, MUJOCO_GL="glfw", DISPLAY=None, WAYLAND_DISPLAY=None)
    assert done.returncode == 0, done.stderr[-2000:]
    said = json.loads(done.stdout.strip().splitlines()[-1])
    refusals = said[:3]
    assert [r.get("key") for r in refusals] == ["render_mode"] * 3
    assert len({r["error"] for r in refusals}) == 1 and "MUJOCO_GL = glfw" in refusals[0]["error"]
    assert said[3] == {"stepped": True}


def test_an_invalid_mujoco_gl_is_refused_only_where_something_draws():
    """MuJoCo does not even import with a MUJOCO_GL it does not know: `sim` sets it aside,
    so the env without rendering runs, and rgb_array is one line naming MUJOCO_GL."""
    done = _python(TWICE, MUJOCO_GL="bogus-gl")
    assert done.returncode == 0, done.stderr[-2000:]
    said = json.loads(done.stdout.strip().splitlines()[-1])
    assert [r.get("key") for r in said[:3]] == ["MUJOCO_GL"] * 3
    assert "'bogus-gl'" in said[0]["error"] and "\n" not in said[0]["error"]
    assert said[3] == {"stepped": True}
