"""What `auvsim check` does: a scenario's clearances from the basin against its `[checks]`
margins, over a run (`check_scenario`) or without one (`static_check`: the poses the scenario
implies). The initial pose is checked by every run (`sim.run.setup.check_initial_pose`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import mujoco
import numpy as np

from sim.run.loop import Loop
from sim.run.runner import run_batch
from sim.run.scenario import Scenario
from sim.run.setup import margins_of
from sim.run.warnings import scenario_vehicle_sanity
from sim.world.clearance import ClearanceReport, StaticItem, distances_at, rounded
from sim.world.tank import SURFACE, WALLS, WORLD_GEOMS


def check_scenario(scenario: Scenario) -> ClearanceReport:
    """Run `scenario` and report its minimum clearances against `[checks]`, with every event
    of the run (contacts, waypoints)."""
    result = run_batch([scenario])[0]
    report = result.clearance
    report.events = list(result.events)
    report.warnings = scenario_vehicle_sanity(scenario)
    return report


def static_check(scenario: Scenario) -> ClearanceReport:
    """Check the initial pose, every commanded depth and every waypoint against the basin's
    margins without running: the hull is placed (level, for depths and waypoints) and MuJoCo's
    distance queries give its clearances. Every input a run refuses before its first sample
    is refused here too (an `InputError` naming the key: the controller's weights or gains,
    the instruments, the faults against the vehicle), from the run's own loop, built and not
    stepped; a scenario's own controller (`type = "python"`) is built, so its code runs."""
    loop = Loop([scenario])
    # The run's own model of the scene (either family's, either path): the hull and the basin.
    physics, tank = loop.model, loop.tank
    names = [n for n in WORLD_GEOMS if mujoco.mj_name2id(physics, mujoco.mjtObj.mjOBJ_GEOM, n) >= 0]
    items: list[StaticItem] = []
    eta0 = loop.setups[0].eta0
    margins = margins_of(scenario)

    def add(what: str, key: str, eta: np.ndarray, geoms: Sequence[str], t_s: float) -> None:
        dist = distances_at(physics, eta, geoms)
        for name in geoms:
            margin, start = margins.for_geom(name)
            if margin is None or t_s < start - 1e-9:
                continue
            items.append(
                StaticItem(
                    what=what,
                    key=key,
                    geom=name,
                    clearance_m=dist[name][0],
                    margin_m=margin,
                    position=[rounded(v) for v in eta[:3]],
                )
            )

    add("initial pose", "initial", eta0, names, 0.0)
    vertical = [n for n in names if n in (SURFACE, "basin_floor")]
    walls = [n for n in names if n in WALLS]
    end = scenario.run.duration_s
    # A vehicle told positions holds each (x, y) at the depth and heading it is told then.
    at = np.array([eta0[0], eta0[1], eta0[2], 0.0, 0.0, eta0[5]])
    for i, c in enumerate(scenario.commands):
        if c.heading_deg is not None:
            at[5] = math.radians(c.heading_deg)
        if c.depth_m is not None:
            at[2] = c.depth_m
            eta = np.array([eta0[0], eta0[1], c.depth_m, 0.0, 0.0, eta0[5]])
            # A commanded depth is a steady state: every margin that applies by the run's end.
            add(f"commanded depth {c.depth_m:g} m", f"commands[{i}].depth_m", eta, vertical, end)
        if c.x_m is not None or c.y_m is not None:
            at[0] = at[0] if c.x_m is None else c.x_m
            at[1] = at[1] if c.y_m is None else c.y_m
            where = f"commanded position ({at[0]:g}, {at[1]:g}) m"
            add(where, f"commands[{i}]", at.copy(), walls + vertical, end)
    g = scenario.guidance
    if g is not None:
        prev = (float(eta0[0]), float(eta0[1]))
        depth = float(eta0[2])
        for i, wp in enumerate(g.waypoints):
            psi = math.atan2(wp.y_m - prev[1], wp.x_m - prev[0])
            if wp.depth_m is not None:
                depth = wp.depth_m
                eta = np.array([wp.x_m, wp.y_m, depth, 0.0, 0.0, psi])
                add(f"waypoint {i} depth", f"guidance.waypoints[{i}].depth_m", eta, vertical, end)
            eta = np.array([wp.x_m, wp.y_m, depth, 0.0, 0.0, psi])
            add(f"waypoint {i}", f"guidance.waypoints[{i}]", eta, walls, end)
            prev = (wp.x_m, wp.y_m)
    return ClearanceReport(
        scenario=scenario.name,
        path=scenario.path,
        mode="static",
        tank=tank.describe(),
        static=items,
        sample="the hull placed at each pose the scenario implies (level for depths and "
        "waypoints, heading along the leg), clearances by mj_geomDistance",
        warnings=scenario_vehicle_sanity(scenario),
    )
