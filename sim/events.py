"""What happened during a run, typed: one class per kind of event.

Every layer that sees something happen makes its event here: the clearance tracker a contact
(sim/world/clearance.py), the fault schedule a thruster's fault and its detection
(sim/dynamics/faults.py), the waypoint guidance a waypoint reached (sim/run/guidance.py), the
reconfigurable LQ a change of design (controllers/servo.py). The readers (the warnings, the
recording, summary.json) read the fields; `as_json()` is summary.json's form of each, with the
keys in a fixed order so that the same run gives the same bytes. Both it and `details()` (the
values the recording shows) come from one table per kind, `layout`: which fields summary.json
holds after `t_s` and `kind`, in order.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, fields
from typing import Any, ClassVar

Position = tuple[float, float, float]
# Keys of summary.json's form that the recording's text does not repeat: the time and kind it
# shows otherwise, the description it starts with, and the place it puts the label at.
_NOT_DETAILS = frozenset({"t_s", "kind", "what", "position"})
# A field of (name, value) pairs: each pair is a key of its own (a fault's values).
_PAIRS = frozenset({"values"})


def json_value(value: Any) -> Any:
    """A field's value as summary.json holds it: tuples (positions, pairs) as lists, a typed
    record by its own `as_json()`."""
    if isinstance(value, tuple | list):
        return [json_value(v) for v in value]
    if hasattr(value, "as_json"):
        return value.as_json()
    return value


def fields_json(record: Any) -> dict[str, Any]:
    """A dataclass's fields, in their order, as summary.json holds them (`json_value`): the
    `as_json()` of a record that writes every field as it is."""
    return {f.name: json_value(getattr(record, f.name)) for f in fields(record)}


@dataclass(frozen=True)
class Event:
    """Something that happened at `t_s` (s): its kind and a one-line description."""

    t_s: float
    what: str
    kind: ClassVar[str] = "event"
    # The fields summary.json holds after `t_s` and `kind`, in its order.
    layout: ClassVar[tuple[str, ...]] = ("what",)

    @property
    def position_m(self) -> Position | None:
        """Where it happened (NED, m), None when it is where the vehicle was at `t_s`."""
        return None

    def _items(self) -> Iterator[tuple[str, Any]]:
        for name in self.layout:
            value = getattr(self, name)
            if name in _PAIRS:
                yield from value
            else:
                yield name, json_value(value)

    def details(self) -> dict[str, Any]:
        """The kind's own values (the recording's text shows them): summary.json's, but the
        time, the kind, the description and the place."""
        return {k: v for k, v in self._items() if k not in _NOT_DETAILS}

    def as_json(self) -> dict[str, Any]:
        return {"t_s": self.t_s, "kind": self.kind, **dict(self._items())}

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
    layout: ClassVar[tuple[str, ...]] = (
        "geom",
        "what",
        "position",
        "vehicle_position",
        "approach_speed_mps",
    )

    @property
    def position_m(self) -> Position:
        return self.position


@dataclass(frozen=True)
class ContactEnd(Event):
    """The hull leaves a basin geom: how long it touched and how deep it went."""

    geom: str = ""
    duration_s: float = 0.0
    max_penetration_m: float = 0.0
    kind: ClassVar[str] = "contact_end"
    layout: ClassVar[tuple[str, ...]] = ("geom", "what", "duration_s", "max_penetration_m")


@dataclass(frozen=True)
class WaypointReached(Event):
    """The guidance reached waypoint `index` (0-based) where the position fix said it was."""

    index: int = 0
    position: Position = (0.0, 0.0, 0.0)
    kind: ClassVar[str] = "waypoint_reached"
    # Its description ("waypoint 2 reached") says no more than its index.
    layout: ClassVar[tuple[str, ...]] = ("index", "position")

    @property
    def position_m(self) -> Position:
        return self.position


@dataclass(frozen=True)
class FaultOnset(Event):
    """A thruster's fault begins: the fault's kind and its values."""

    thruster: int = 1  # 1..4, the paper's numbering
    fault: str = ""  # lost, stuck, degraded, limited
    values: tuple[tuple[str, float], ...] = ()  # n_rps, thrust_factor or n_min_rps, n_max_rps
    kind: ClassVar[str] = "fault"
    layout: ClassVar[tuple[str, ...]] = ("what", "thruster", "fault", "values")


@dataclass(frozen=True)
class FaultDetected(FaultOnset):
    """The controller learns of a thruster's fault, `delay_s` after its onset."""

    delay_s: float = 0.0
    kind: ClassVar[str] = "fault_detected"
    layout: ClassVar[tuple[str, ...]] = ("what", "delay_s", *FaultOnset.layout[1:])


@dataclass(frozen=True)
class Reconfigured(Event):
    """The reconfigurable LQ switched to design `design` (0 is the nominal one)."""

    design: int = 0
    kind: ClassVar[str] = "reconfigured"
    layout: ClassVar[tuple[str, ...]] = ("what", "design")


def sorted_events(events: list[Event]) -> list[Event]:
    """Events in time order, ties by kind (a stable order: the same run, the same list)."""
    return sorted(events, key=lambda e: e.sort_key)
