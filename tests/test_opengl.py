"""MuJoCo's OpenGL backend variable (sim/opengl.py): the values MuJoCo imports with, and an
invalid one set aside before MuJoCo's first import, so that the commands that draw nothing
run and those that draw refuse naming MUJOCO_GL."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from sim import opengl

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.parametrize(
    ("value", "system", "valid"),
    [
        ("egl", "Linux", True),
        (" EGL ", "Linux", True),  # MuJoCo lower-cases and strips
        ("osmesa", "Linux", True),
        ("", "Linux", True),
        ("disabled", "Linux", True),
        ("glfw", "Darwin", True),
        ("egl", "Darwin", False),
        ("wgl", "Linux", False),
        ("eg", "Linux", False),
    ],
)
def test_the_values_mujoco_imports_with(value, system, valid):
    assert opengl.is_valid(value, system) is valid


def _auvsim(*args: str, gl: str, cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "MUJOCO_GL": gl}
    return subprocess.run(
        [sys.executable, "-m", "sim.cli", *args], cwd=cwd, env=env, capture_output=True,
        text=True, timeout=300,
    )  # fmt: skip


def test_mujoco_refuses_an_unknown_backend_at_import(tmp_path):
    """The reason for the module: plain MuJoCo does not import with it."""
    env = {**os.environ, "MUJOCO_GL": "bogus-gl"}
    done = subprocess.run(
        [sys.executable, "-c", "import mujoco"], cwd=tmp_path, env=env, capture_output=True,
        text=True, timeout=120,
    )  # fmt: skip
    assert done.returncode != 0 and "MUJOCO_GL" in done.stderr


def test_a_run_needs_no_opengl_and_mjview_names_mujoco_gl(tmp_path):
    scenario = tmp_path / "short.toml"
    scenario.write_text(
        f'name = "short"\nextends = "{(ROOT / "scenarios" / "tank_test.toml").as_posix()}"\n'
        "paper_checks = []\n[run]\nduration_s = 0.5\n[checks]\nsurface_from_s = 0.5\n",
        encoding="utf-8",
    )
    run = _auvsim(
        "run",
        str(scenario),
        "--out",
        str(tmp_path / "out"),
        "--no-rrd",
        gl="bogus-gl",
        cwd=tmp_path,
    )
    assert run.returncode == 0, run.stderr[-2000:]
    assert (tmp_path / "out" / "trajectory.csv").is_file()
    view = _auvsim("mjview", str(scenario), gl="bogus-gl", cwd=tmp_path)
    assert view.returncode == 2, view.stderr[-2000:]
    line = view.stderr.strip().splitlines()[-1]
    assert "MUJOCO_GL" in line and "'bogus-gl'" in line and "Traceback" not in view.stderr
