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
