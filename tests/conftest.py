"""Shared fixtures: the packaged vehicle, its MuJoCo physics and small helpers."""

from __future__ import annotations

import copy
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from sim.dynamics.vehicle import Vehicle, load_vehicle
from sim.run.scenario import Scenario, parse_scenario
from sim.tomlfile import dotted, read_toml
from sim.world import plugin
from sim.world.python_physics import AUVPhysics

# models/scene.xml carries the native force law: plain MuJoCo needs its library to load it.
plugin.load_library()

ROOT = Path(__file__).resolve().parent.parent
MODELS = ROOT / "models"
SCENARIOS = ROOT / "scenarios"
# Scenarios built to fail (a wall strike, ...): every file in scenarios/ passes its own check.
TEST_SCENARIOS = ROOT / "tests" / "scenarios"
VEHICLE_TOML = MODELS / "dusauv.toml"
VEHICLE_XML = MODELS / "dusauv.xml"


def scenario_with(path: Path, **changes: Any) -> Scenario:
    """The scenario file at `path` with some of its tables changed: a dict updates the table
    of that name (made if missing), anything else replaces it."""
    data = copy.deepcopy(read_toml(path))
    for section, values in changes.items():
        if isinstance(values, dict):
            data.setdefault(section, {}).update(values)
        else:
            data[section] = values
    return parse_scenario(data, path)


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
