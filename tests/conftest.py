"""Shared fixtures: the packaged vehicle, its MuJoCo physics and small helpers; the run
directories the figure tests draw (tests/outputs/test_plots.py, tests/cli/test_plot.py); the
short Monte Carlo sweep the sweep tests share (tests/study/, tests/outputs/test_sweep_files.py,
tests/cli/test_sweep.py)."""

from __future__ import annotations

import copy
import math
import os
import shutil
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import settings

from sim.api import sweep
from sim.cli import main
from sim.dynamics.vehicle import Vehicle, load_vehicle
from sim.run.scenario import Scenario, parse_scenario
from sim.tomlfile import dotted, read_toml
from sim.world import plugin
from sim.world.python_physics import AUVPhysics

# models/scene.xml carries the native force law: plain MuJoCo needs its library to load it.
plugin.load_library()

# The property tests draw the same examples on every run (a red CI is then a change of ours,
# not a lucky draw); `HYPOTHESIS_PROFILE=explore` draws new ones, to look for what the fixed
# set misses (it found the [tune.params] table with neither bound).
settings.register_profile("deterministic", derandomize=True)
settings.register_profile("explore", derandomize=False)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "deterministic"))

ROOT = Path(__file__).resolve().parent.parent
MODELS = ROOT / "models"
SCENARIOS = ROOT / "scenarios"
# Scenarios built to fail (a wall strike, ...): every file in scenarios/ passes its own check.
TEST_SCENARIOS = ROOT / "tests" / "scenarios"
VEHICLE_TOML = MODELS / "dusauv" / "dusauv.toml"
VEHICLE_XML = MODELS / "dusauv" / "dusauv.xml"


# A controller whose factory changes the current directory (user code may do anything):
# the outputs of a run or a sweep must not move with it (tests/cli/test_run.py, test_sweep.py).
WANDERS = """
import os
import numpy as np

def make(spec):
    os.makedirs("elsewhere", exist_ok=True)
    os.chdir("elsewhere")
    return lambda m, c: np.full((spec.n_vehicles, 4), 3.0)
"""


def scenario_with(path: Path, *, current: dict | None = None, **changes: Any) -> Scenario:
    """The scenario file at `path` with some of its tables changed: a dict updates the table
    of that name (made if missing), anything else replaces it; `current`, when given,
    replaces the file's `[current]` table whole."""
    data = copy.deepcopy(read_toml(path))
    if current is not None:
        data["current"] = copy.deepcopy(current)
    for section, values in changes.items():
        if isinstance(values, dict):
            data.setdefault(section, {}).update(values)
        else:
            data[section] = values
    return parse_scenario(data, path)


def short_tank_test(duration_s: float = 3.0, **changes: Any) -> Scenario:
    """scenarios/tank_test.toml cut to its first `duration_s` seconds: its first command only
    and no paper checks (both would fall after the end), the surface checked from the start
    of what is left; other tables changed as `scenario_with` changes them."""
    path = SCENARIOS / "tank_test.toml"
    data = read_toml(path)
    changes.setdefault("paper_checks", [])
    changes.setdefault("commands", data["commands"][:1])
    run = {"duration_s": duration_s, **changes.pop("run", {})}
    checks = {"surface_from_s": min(data["checks"]["surface_from_s"], duration_s)}
    checks.update(changes.pop("checks", {}))
    return scenario_with(path, run=run, checks=checks, **changes)


# A current that varies in time and with depth (not round numbers: every component counts).
VARYING_CURRENT = {
    "speed_mps": 0.3,
    "direction_deg": 120.0,
    "down_mps": 0.01,
    "variation": {
        "speed_std_mps": 0.05,
        "speed_tau_s": 20.0,
        "direction_std_deg": 15.0,
        "direction_tau_s": 30.0,
        "seed": 3,
    },
}


def open_water_tank_test(current: dict | None = None, **sections: Any) -> Scenario:
    """The tank test (LQ servo, Table 1 start, heading step at 20 s) in open water, 60 s."""
    run = {"duration_s": 60.0, **sections.pop("run", {})}
    sections.setdefault("paper_checks", [])  # the basin's statements; some runs are shorter
    tank = {"kind": "open_water"}
    return scenario_with(
        SCENARIOS / "tank_test.toml", current=current, tank=tank, run=run, **sections
    )


# The tank test's first statements, 27 s of it from R x 100: what `auvsim tune` starts from.
TUNE_CHECKS = [
    ("depth_hold", "max_error", "depth", "window_s = [15.0, 19.9]\nlimit = 0.05"),
    ("heading_hold", "max_error", "heading", "window_s = [15.0, 19.9]\nlimit = 2.0"),
    ("speed_at_20s", "error_at", "speed", "t_s = 20.0\nlimit = 0.05"),
    ("all_four_saturated", "all_saturated", None, "window_s = [20.0, 27.0]\nmin_duration_s = 1.0"),
    ("speed_dip", "min_in_window", "speed", "window_s = [20.0, 27.0]\nrange = [0.35, 0.65]"),
]


def tune_scenario(folder: Path, *, checks: bool = True) -> Path:
    """A scenario file in `folder` for `auvsim tune`: the TUNE_CHECKS, or none."""
    text = f'extends = "{SCENARIOS / "tank_test.toml"}"\nname = "tank_tune_27s"\n'
    if not checks:
        text += "paper_checks = []\n"
    text += "[controller.R]\nuT = 100.0\n[run]\nduration_s = 27.0\n"
    for cid, kind, signal, rest in TUNE_CHECKS if checks else []:
        text += f'\n[[paper_checks]]\nid = "{cid}"\nstatement = "{cid}"\nkind = "{kind}"\n'
        text += (f'signal = "{signal}"\n' if signal else "") + rest + "\n"
    path = folder / ("tune.toml" if checks else "no_checks.toml")
    path.write_text(text, encoding="utf-8")
    return path


def heavy_with_wrong_volume(folder: Path) -> Path:
    """A copy of models/bluerov2_heavy under `folder` whose hull volume (0.0120 m^3 against the
    file's 0.0134) misses m / rho by more than the sanity check's tolerance: a hand-edited
    vehicle that warns (sim/world/vehicle_sanity.py)."""
    heavy = folder / "heavy"
    shutil.copytree(MODELS / "bluerov2_heavy", heavy)
    toml = heavy / "vehicle.toml"
    text = toml.read_text()
    old = "volume = { value = 0.0134,"
    assert old in text
    toml.write_text(text.replace(old, "volume = { value = 0.0120,", 1))
    return heavy


def run_refused(tmp_path: Path, text: str, capsys: Any, *options: str) -> tuple[int, str]:
    """`auvsim run` (with `options`) of a scenario `text` written in `tmp_path` that must be
    refused: its exit code and its one line on stderr; no run directory is left."""
    path = tmp_path / "s.toml"
    path.write_text(text)
    code = main(["run", str(path), "--out", str(tmp_path / "out"), *options])
    err = capsys.readouterr().err.strip()
    assert not (tmp_path / "out").exists()
    assert len(err.splitlines()) == 1
    return code, err


def tree_nodes(node: Any, prefix: tuple = ()) -> list[tuple[tuple, Any]]:
    """Every (path, value) of a TOML document's tree, itself first; list items by index."""
    out = [(prefix, node)]
    if isinstance(node, dict):
        for k, v in node.items():
            out += tree_nodes(v, (*prefix, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            out += tree_nodes(v, (*prefix, i))
    return out


def has_key(data: Any, key: str) -> bool:
    """Whether the dotted `key` (as `dotted` writes it) is a path of `data`."""
    return any(dotted(p) == key for p, _ in tree_nodes(data))


@pytest.fixture
def strict_rerun():
    """Rerun logging mistakes raise instead of warning (the recording tests use it)."""
    import rerun as rr

    previous = rr.strict_mode()
    rr.set_strict_mode(True)
    yield
    rr.set_strict_mode(previous)


@pytest.fixture(scope="session")
def vehicle() -> Vehicle:
    return load_vehicle(VEHICLE_TOML)


@pytest.fixture
def physics(vehicle: Vehicle) -> AUVPhysics:
    return AUVPhysics.from_files(VEHICLE_XML, vehicle)


def table1(vehicle: Vehicle) -> tuple[np.ndarray, np.ndarray]:
    """Table 1's initial (eta, nu) in SI units and radians."""
    s = vehicle.params.initial_states["table1"]
    eta = np.array([s.x, s.y, s.z, math.radians(s.phi), math.radians(s.theta), math.radians(s.psi)])
    nu = np.array([s.u, s.v, s.w, s.p, s.q, s.r])
    return eta, nu


def run_open_loop(
    physics: AUVPhysics,
    schedule: list[tuple[float, list[float]]],
    duration_s: float,
    *,
    sample_s: float = 0.1,
) -> tuple[np.ndarray, np.ndarray]:
    """Step `physics` under a piecewise-constant propeller schedule; (t, states) per sample."""
    dt = physics.model.opt.timestep
    sub = round(sample_s / dt)
    samples = round(duration_s / sample_s)
    k = 0
    times, states = [physics.time], [physics.state()]
    for i in range(samples):
        t = i * sample_s
        while k < len(schedule) and schedule[k][0] <= t + 1e-9:
            physics.set_command(np.asarray(schedule[k][1], dtype=float))
            k += 1
        physics.step(sub)
        times.append(physics.time)
        states.append(physics.state())
    return np.array(times), np.array(states)


# --- the figure tests' runs ------------------------------------------------------------------
@pytest.fixture(scope="session")
def runs(tmp_path_factory):
    """Two run directories: the tank test (LQ) and the open-loop cruise."""
    root = tmp_path_factory.mktemp("runs")
    for name in ("tank_test", "open_loop_cruise"):
        out = root / name
        assert main(["run", str(SCENARIOS / f"{name}.toml"), "--out", str(out), "--no-rrd"]) == 0
    return root / "tank_test", root / "open_loop_cruise"


@pytest.fixture(scope="session")
def written(runs, tmp_path_factory):
    """The five figures of both runs, written by `auvsim plot`."""
    out = tmp_path_factory.mktemp("figures") / "figs"
    assert main(["plot", str(runs[0]), str(runs[1]), "--out", str(out)]) == 0
    return out


# --- the sweep tests' sweep ------------------------------------------------------------------
# The runs are a 4 s tank test (4 runs, about 0.2 s each with the Python force law).
SWEEP_SHORT_BASE = f"""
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

SWEEP_MC = """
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


@pytest.fixture(scope="session")
def sweep_dir(tmp_path_factory) -> Path:
    """A folder with the sweep's base (short.toml) and the sweep (mc.toml)."""
    folder = tmp_path_factory.mktemp("sweep")
    (folder / "short.toml").write_text(SWEEP_SHORT_BASE, encoding="utf-8")
    (folder / "mc.toml").write_text(SWEEP_MC, encoding="utf-8")
    return folder


@pytest.fixture(scope="session")
def sweep_reference(sweep_dir):
    """The sweep in this process, one chunk, written out: (out dir, table)."""
    out = sweep_dir / "ref"
    table = sweep(sweep_dir / "mc.toml", out=out, workers=1, chunk_size=4)
    return out, table


# The suite writes nothing into the working tree, only into temporary folders: what `git
# status` shows at the end of a session that it did not show at its start (an untracked or
# ignored file such as MUJOCO_LOG.TXT, a changed tracked file) fails the session. The test
# tools' own caches are the suite's files, not the tree's: Python's bytecode, pytest's and
# hypothesis's caches (all in .gitignore).
TOOL_CACHES = ("__pycache__", ".pytest_cache", ".hypothesis")
_TREE_AT_START = pytest.StashKey[set[str] | None]()
_TREE_WRITTEN = pytest.StashKey[list[str]]()


def tree_status(root: Path = ROOT) -> set[str] | None:
    """`git status` of the working tree at `root`, ignored files included, one entry a
    line, the tools' caches left out; None outside a git checkout."""
    try:
        done = subprocess.run(
            ["git", "status", "--porcelain", "--ignored"],
            cwd=root, capture_output=True, text=True, timeout=120,
        )  # fmt: skip
    except (OSError, subprocess.TimeoutExpired):
        return None
    if done.returncode != 0:
        return None
    lines = done.stdout.splitlines()
    return {line for line in lines if not any(c in Path(line[3:]).parts for c in TOOL_CACHES)}


def pytest_sessionstart(session: pytest.Session) -> None:
    session.config.stash[_TREE_AT_START] = tree_status()


@pytest.hookimpl(tryfirst=True)
def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    before = session.config.stash.get(_TREE_AT_START, None)
    after = tree_status() if before is not None else None
    written = sorted(after - before) if after is not None and before is not None else []
    session.config.stash[_TREE_WRITTEN] = written
    if written and session.exitstatus == pytest.ExitCode.OK:
        session.exitstatus = pytest.ExitCode.TESTS_FAILED


def pytest_terminal_summary(terminalreporter, exitstatus: int, config: pytest.Config) -> None:
    written = config.stash.get(_TREE_WRITTEN, [])
    if written:
        terminalreporter.write_line(
            "FAILED: the suite wrote into the working tree (git status): " + "; ".join(written),
            red=True,
        )
