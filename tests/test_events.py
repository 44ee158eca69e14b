"""The typed events of a run (sim/events.py): summary.json's form of each with its keys in a
fixed order, the values the recording shows, where each happened, and the stable order of a
run's events."""

from __future__ import annotations

import dataclasses
import json

from sim.events import (
    Contact,
    ContactEnd,
    Event,
    FaultDetected,
    FaultOnset,
    Reconfigured,
    WaypointReached,
    fields_json,
    sorted_events,
)

CONTACT = Contact(
    t_s=15.75,
    what="hull hits the east wall",
    geom="basin_wall_east",
    position=(1.0, 47.0, 1.2),
    vehicle_position=(1.0, 45.75, 1.2),
    approach_speed_mps=0.99,
)


def _fields(event: Event) -> list[str]:
    return [f.name for f in dataclasses.fields(event)]


def test_each_kind_has_its_name():
    kinds = [
        cls.kind
        for cls in (
            Event,
            Contact,
            ContactEnd,
            WaypointReached,
            FaultOnset,
            FaultDetected,
            Reconfigured,
        )
    ]
    assert kinds == [
        "event",
        "contact",
        "contact_end",
        "waypoint_reached",
        "fault",
        "fault_detected",
        "reconfigured",
    ]
    # The kind is the class's, not a field: it is not in the dataclass's own fields.
    assert CONTACT.kind == "contact" and "kind" not in _fields(CONTACT)


def test_summary_json_keys_come_in_a_fixed_order():
    assert list(CONTACT.as_json()) == [
        "t_s",
        "kind",
        "geom",
        "what",
        "position",
        "vehicle_position",
        "approach_speed_mps",
    ]
    assert CONTACT.as_json()["position"] == [1.0, 47.0, 1.2]  # a list: JSON has no tuples
    end = ContactEnd(t_s=16.0, what="leaves", geom="basin_floor", duration_s=0.25)
    assert end.as_json() == {
        "t_s": 16.0,
        "kind": "contact_end",
        "geom": "basin_floor",
        "what": "leaves",
        "duration_s": 0.25,
        "max_penetration_m": 0.0,
    }
    wp = WaypointReached(t_s=14.4, what="waypoint 0 reached", index=0, position=(6.0, 14.0, 1.0))
    assert list(wp.as_json()) == ["t_s", "kind", "index", "position"]
    # The same event, the same bytes.
    assert json.dumps(CONTACT.as_json()) == json.dumps(
        Contact(**{k: getattr(CONTACT, k) for k in _fields(CONTACT)}).as_json()
    )


def test_details_are_the_kinds_own_values():
    onset = FaultOnset(
        t_s=15.0, what="thruster 2 lost", thruster=2, fault="lost", values=(("n_rps", 0.0),)
    )
    assert onset.details() == {"thruster": 2, "fault": "lost", "n_rps": 0.0}
    assert onset.as_json() == {
        "t_s": 15.0,
        "kind": "fault",
        "what": "thruster 2 lost",
        "thruster": 2,
        "fault": "lost",
        "n_rps": 0.0,
    }
    detected = FaultDetected(
        t_s=15.5, what="detected", thruster=2, fault="lost", values=(("n_rps", 0.0),), delay_s=0.5
    )
    assert list(detected.details()) == ["delay_s", "thruster", "fault", "n_rps"]
    assert isinstance(detected, FaultOnset) and detected.kind != onset.kind
    assert Reconfigured(t_s=15.5, what="LQ design 1", design=1).details() == {"design": 1}
    assert CONTACT.details()["vehicle_position"] == [1.0, 45.75, 1.2]


def test_where_an_event_happened():
    assert CONTACT.position_m == (1.0, 47.0, 1.2)
    wp = WaypointReached(t_s=1.0, what="w", index=2, position=(3.0, 4.0, 5.0))
    assert wp.position_m == (3.0, 4.0, 5.0)
    # The others happened where the vehicle was: the readers interpolate its position.
    for e in (
        ContactEnd(t_s=1.0, what="x"),
        FaultOnset(t_s=1.0, what="x"),
        Reconfigured(t_s=1.0, what="x"),
    ):
        assert e.position_m is None


def test_events_sort_by_time_then_kind_and_keep_their_order_otherwise():
    a = FaultOnset(t_s=15.0, what="thruster 2 lost", thruster=2)
    b = FaultDetected(t_s=15.5, what="thruster 2 detected", thruster=2)
    c = Reconfigured(t_s=15.5, what="design 1", design=1)
    d = Contact(t_s=15.5, what="first contact", geom="basin_floor")
    e = Contact(t_s=15.5, what="second contact", geom="basin_wall_east")
    ordered = sorted_events([c, e, b, a, d])
    assert ordered == [a, e, d, b, c]  # contact < fault_detected < reconfigured; ties stable
    assert [x.sort_key for x in ordered] == sorted(x.sort_key for x in [a, b, c, d, e])
    assert sorted_events([]) == []


KINDS = (Contact, ContactEnd, WaypointReached, FaultOnset, FaultDetected, Reconfigured)


def test_both_forms_come_from_one_table_of_fields():
    """Each kind's `layout` is summary.json's keys after t_s and kind, every one a field of
    the kind (a fault's `values` one key per pair); the recording's `details()` is the same
    without the time, kind, description and place. Every field is in it but the time and a
    waypoint's description, which says no more than its index."""
    for cls in KINDS:
        fields = _fields(cls(t_s=0.0, what=""))
        assert set(cls.layout) <= set(fields), cls
        left_out = set(fields) - set(cls.layout)
        assert left_out == ({"t_s", "what"} if cls is WaypointReached else {"t_s"}), cls
    detected = FaultDetected(
        t_s=2.0,
        what="thruster 1 limited detected",
        thruster=1,
        fault="limited",
        values=(("n_min_rps", -1.0), ("n_max_rps", 2.0)),
        delay_s=0.5,
    )
    events = [CONTACT, ContactEnd(t_s=1.0, what="leaves", geom="basin_floor"), detected]
    events.append(WaypointReached(t_s=3.0, what="waypoint 1 reached", index=1))
    for e in events:
        shown = {k: v for k, v in e.as_json().items() if k not in ("t_s", "kind", "what")}
        shown.pop("position", None)
        assert e.details() == shown
    assert list(detected.as_json())[2:] == [
        "what",
        "delay_s",
        "thruster",
        "fault",
        "n_min_rps",
        "n_max_rps",
    ]


@dataclasses.dataclass(frozen=True)
class _Leg:
    index: int
    where: tuple[float, float]

    def as_json(self) -> dict:
        return fields_json(self)


@dataclasses.dataclass(frozen=True)
class _Route:
    legs: tuple[_Leg, ...]
    finished: bool
    note: str | None = None


def test_a_record_written_as_its_fields_is_its_fields_in_order():
    """`fields_json`: every field in its order, tuples as lists, a record by its as_json()."""
    route = _Route(legs=(_Leg(0, (1.0, 2.0)), _Leg(1, (3.0, 4.0))), finished=True)
    assert fields_json(route) == {
        "legs": [{"index": 0, "where": [1.0, 2.0]}, {"index": 1, "where": [3.0, 4.0]}],
        "finished": True,
        "note": None,
    }
    assert list(fields_json(route)) == ["legs", "finished", "note"]
    assert json.loads(json.dumps(fields_json(route))) == fields_json(route)
