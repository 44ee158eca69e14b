"""What happened during a run, typed: one class per kind of event.

Every layer that sees something happen makes its event here: the clearance tracker a contact
(sim/world/clearance.py), the fault schedule a thruster's fault and its detection
(sim/dynamics/faults.py), the waypoint guidance a waypoint reached (sim/run/guidance.py), the
reconfigurable LQ a change of design (controllers/servo.py). The readers (the warnings, the
recording, summary.json) read the fields; `as_json()` is summary.json's form of each, with the
keys in a fixed order so that the same run gives the same bytes.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

Position = tuple[float, float, float]


@dataclass(frozen=True)
class Event:
    """Something that happened at `t_s` (s): its kind and a one-line description."""

    t_s: float
    what: str
    kind: ClassVar[str] = "event"

    @property
    def position_m(self) -> Position | None:
        """Where it happened (NED, m), None when it is where the vehicle was at `t_s`."""
        return None

    def details(self) -> dict[str, Any]:
        """The kind's own values (the recording's text shows them)."""
        return {}

    def as_json(self) -> dict[str, Any]:
        return {"t_s": self.t_s, "kind": self.kind, "what": self.what, **self.details()}

    @property
    def sort_key(self) -> tuple[float, str]:
        return (self.t_s, self.kind)


@dataclass(frozen=True)
class Contact(Event):
    """The hull touches a basin geom: where (the midpoint of hull and wall), the vehicle's
    position and the approach speed before the contact acted."""

    geom: str = ""
    position: Position = (0.0, 0.0, 0.0)
    vehicle_position: Position = (0.0, 0.0, 0.0)
    approach_speed_mps: float = 0.0
    kind: ClassVar[str] = "contact"

    @property
    def position_m(self) -> Position:
        return self.position

    def details(self) -> dict[str, Any]:
        return {
            "geom": self.geom,
            "vehicle_position": list(self.vehicle_position),
            "approach_speed_mps": self.approach_speed_mps,
        }

    def as_json(self) -> dict[str, Any]:
        return {
            "t_s": self.t_s,
            "kind": self.kind,
            "geom": self.geom,
            "what": self.what,
            "position": list(self.position),
            "vehicle_position": list(self.vehicle_position),
            "approach_speed_mps": self.approach_speed_mps,
        }


@dataclass(frozen=True)
class ContactEnd(Event):
    """The hull leaves a basin geom: how long it touched and how deep it went."""

    geom: str = ""
    duration_s: float = 0.0
    max_penetration_m: float = 0.0
    kind: ClassVar[str] = "contact_end"

    def details(self) -> dict[str, Any]:
        return {
            "geom": self.geom,
            "duration_s": self.duration_s,
            "max_penetration_m": self.max_penetration_m,
        }

    def as_json(self) -> dict[str, Any]:
        return {
            "t_s": self.t_s,
            "kind": self.kind,
            "geom": self.geom,
            "what": self.what,
            "duration_s": self.duration_s,
            "max_penetration_m": self.max_penetration_m,
        }


@dataclass(frozen=True)
class WaypointReached(Event):
    """The guidance reached waypoint `index` (0-based) where the position fix said it was."""

    index: int = 0
    position: Position = (0.0, 0.0, 0.0)
    kind: ClassVar[str] = "waypoint_reached"

    @property
    def position_m(self) -> Position:
        return self.position

    def details(self) -> dict[str, Any]:
        return {"index": self.index}

    def as_json(self) -> dict[str, Any]:
        return {
            "t_s": self.t_s,
            "kind": self.kind,
            "index": self.index,
            "position": list(self.position),
        }


@dataclass(frozen=True)
class FaultOnset(Event):
    """A thruster's fault begins: the fault's kind and its values."""

    thruster: int = 1  # 1..4, the paper's numbering
    fault: str = ""  # lost, stuck, degraded, limited
    values: tuple[tuple[str, float], ...] = ()  # n_rps, thrust_factor or n_min_rps, n_max_rps
    kind: ClassVar[str] = "fault"

    def details(self) -> dict[str, Any]:
        return {"thruster": self.thruster, "fault": self.fault, **dict(self.values)}


@dataclass(frozen=True)
class FaultDetected(FaultOnset):
    """The controller learns of a thruster's fault, `delay_s` after its onset."""

    delay_s: float = 0.0
    kind: ClassVar[str] = "fault_detected"

    def details(self) -> dict[str, Any]:
        return {"delay_s": self.delay_s, **super().details()}


@dataclass(frozen=True)
class Reconfigured(Event):
    """The reconfigurable LQ switched to design `design` (0 is the nominal one)."""

    design: int = 0
    kind: ClassVar[str] = "reconfigured"

    def details(self) -> dict[str, Any]:
        return {"design": self.design}


def sorted_events(events: list[Event]) -> list[Event]:
    """Events in time order, ties by kind (a stable order: the same run, the same list)."""
    return sorted(events, key=lambda e: e.sort_key)
