"""The per-step clearance monitor of the first release, kept as an independent reference for
the runner's vectorised tracker (sim/world/clearance.py): after every physics step of a
Python-path `AUVPhysics` it asks MuJoCo's own `mj_geomDistance` for the hull capsule's signed
distance to each basin geom, and dates each contact by interpolating the zero crossing."""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

from sim.world.clearance import rounded
from sim.world.python_physics import AUVPhysics
from sim.world.tank import BASIN_GEOMS, WORLD_GEOMS

_DISTMAX_M = 1.0e4


class ReferenceMonitor:
    """Per-step signed distances from the hull to each world geom present in the model."""

    def __init__(self, physics: AUVPhysics) -> None:
        m = physics.model
        self.names = [
            n for n in WORLD_GEOMS if mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, n) >= 0
        ]
        self.ids = [m.geom(n).id for n in self.names]
        self.hull = physics.hull_geom_id
        self.t: list[float] = []
        self.dist: list[list[float]] = []
        self.events: list[dict[str, Any]] = []
        self._contact = [False] * len(self.names)

    def sample(self, m: mujoco.MjModel, d: mujoco.MjData) -> None:
        mujoco.mj_kinematics(m, d)
        ft = np.zeros(6)
        row = [mujoco.mj_geomDistance(m, d, self.hull, g, _DISTMAX_M, ft) for g in self.ids]
        self.t.append(float(d.time))
        self.dist.append(row)
        k = len(self.t) - 1
        for j, name in enumerate(self.names):
            if name not in BASIN_GEOMS:
                continue
            now = row[j]
            if not self._contact[j] and now < 0.0:
                self._contact[j] = True
                t_hit = self.t[k]
                if k > 0:
                    before = self.dist[k - 1][j]
                    dt = self.t[k] - self.t[k - 1]
                    if before > now and dt > 0:
                        t_hit = self.t[k - 1] + dt * before / (before - now)
                self.events.append({"t_s": rounded(t_hit), "kind": "contact", "geom": name})
            elif self._contact[j] and now >= 0.0:
                self._contact[j] = False
                self.events.append({"t_s": rounded(self.t[k]), "kind": "contact_end", "geom": name})

    def minima(self) -> dict[str, tuple[float, float]]:
        """{geom: (minimum clearance (m), its time (s))} over the whole run."""
        d = np.array(self.dist)
        t = np.array(self.t)
        return {
            n: (float(d[:, j].min()), float(t[np.argmin(d[:, j])]))
            for j, n in enumerate(self.names)
        }


def monitored_run(
    physics: AUVPhysics, commands, *, substeps: int, samples: int
) -> ReferenceMonitor:
    """Step `physics` for `samples` control samples of `substeps` steps, `commands(k)` giving
    sample k's propeller speeds, sampling the monitor after every step (and at the start)."""
    monitor = ReferenceMonitor(physics)
    monitor.sample(physics.model, physics.data)
    for k in range(samples):
        physics.set_command(commands(k))
        for _ in range(substeps):
            physics.step(1)
            monitor.sample(physics.model, physics.data)
    return monitor
