"""Waypoint guidance: line-of-sight (LOS) heading to a list of waypoints in the basin.

Lookahead-based LOS steering (Fossen 2011, *Handbook of Marine Craft Hydrodynamics and
Motion Control*, section 10.3.2): for the leg from p_k to p_{k+1}, with path angle
alpha_k = atan2(y_{k+1} - y_k, x_{k+1} - x_k) and cross-track error
e = -(x - x_k) sin alpha_k + (y - y_k) cos alpha_k, the heading command is

    psi_d = alpha_k + atan(-e / Delta)

with the lookahead distance Delta. The vehicle moves on to the next leg when it is within
the acceptance radius of p_{k+1} or has passed it along the leg. The first leg starts where
the vehicle is when guidance starts; after the last waypoint the heading of the last leg is
held. DUSAUV's sideslip is small, so the course command is used as the heading command.
Pure: `LOSGuidance.update` is a function of its state and the position fix (the
measurement's x, y: with `[navigation]`, the navigation's estimate, not the truth).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from sim.events import WaypointReached
from sim.run.records import GuidanceRecord, WaypointStatus


@dataclass
class LOSGuidance:
    """State of the LOS guidance over a run (the leg index and the leg's start)."""

    waypoints: list[tuple[float, float, float | None]]  # (x, y, depth or None), NED m
    lookahead_m: float
    acceptance_radius_m: float
    from_s: float
    leg: int = 0
    start: tuple[float, float] | None = None
    heading: float | None = None
    events: list[WaypointReached] = field(default_factory=list)

    @property
    def finished(self) -> bool:
        return self.leg >= len(self.waypoints)

    def report(self) -> GuidanceRecord:
        """Each waypoint with the time it was reached (None if it was not), and whether the
        last one was: the run's guidance summary."""
        reached = {e.index: e.t_s for e in self.events}
        return GuidanceRecord(
            waypoints=tuple(
                WaypointStatus(index=i, x_m=x, y_m=y, depth_m=z, reached_s=reached.get(i))
                for i, (x, y, z) in enumerate(self.waypoints)
            ),
            finished=self.finished,
        )

    def update(
        self, t: float, x: float, y: float, z: float = 0.0
    ) -> tuple[float | None, float | None]:
        """(heading command (rad) or None before `from_s`, depth command (m) or None), from
        the NED position fix (x, y); z only labels the events."""
        if t < self.from_s - 1e-9:
            return None, None
        if self.start is None:
            self.start = (x, y)
        while not self.finished:
            tx, ty, _ = self.waypoints[self.leg]
            sx, sy = self.start
            leg_len = math.hypot(tx - sx, ty - sy)
            along = ((x - sx) * (tx - sx) + (y - sy) * (ty - sy)) / leg_len if leg_len > 0 else 0.0
            if math.hypot(tx - x, ty - y) <= self.acceptance_radius_m or along >= leg_len:
                if leg_len > 0:
                    self.heading = math.atan2(ty - sy, tx - sx)  # held after the last one
                px, py, pz = (round(float(v), 9) for v in (x, y, z))
                self.events.append(
                    WaypointReached(
                        t_s=round(float(t), 9),
                        what=f"waypoint {self.leg} reached",
                        index=self.leg,
                        position=(px, py, pz),
                    )
                )
                self.start = (tx, ty)
                self.leg += 1
                continue
            alpha = math.atan2(ty - sy, tx - sx)
            e = -(x - sx) * math.sin(alpha) + (y - sy) * math.cos(alpha)
            self.heading = alpha + math.atan(-e / self.lookahead_m)
            return self.heading, self.waypoints[self.leg][2]
        return self.heading, None
