"""The sections of the scenario's schema, in order: the one list sim/run/scenario.py composes
the `Scenario` from, naming none of them. A feature's section is its module of
sim/run/sections/ (its model and `SECTION`) and one line here.

`SECTIONS` is the order of the scenario's fields: of a schema error's report (the first field
that fails is the one named) and of a dump. `CHECKS` is the order of the checks that span the
scenario, after the driver's (an input that breaks several is named by the first); a section
it does not name checks after those it names, in the order of `SECTIONS`.
"""

from __future__ import annotations

from sim.run.sections import (
    checks,
    commands,
    controller,
    current,
    disturbances,
    faults,
    guidance,
    initial,
    navigation,
    open_loop,
    paper_checks,
    reward,
    run,
    sensors,
    surface,
    tank,
    tune,
    vehicle,
)
from sim.run.sections.base import Section

SECTIONS: tuple[Section, ...] = (
    vehicle.SECTION,
    tank.SECTION,
    surface.SECTION,
    current.SECTION,
    initial.SECTION,
    open_loop.SECTION,
    controller.SECTION,
    commands.SECTION,
    guidance.SECTION,
    checks.SECTION,
    reward.SECTION,
    sensors.SECTION,
    navigation.SECTION,
    paper_checks.SECTION,
    faults.SECTION,
    disturbances.SECTION,
    run.SECTION,
    tune.SECTION,
)
CHECKS: tuple[str, ...] = (
    "open_loop",
    "commands",
    "controller",
    "guidance",
    "navigation",
    "faults",
    "disturbances",
    "current",
    "checks",
    "paper_checks",
    "tune",
)


def check(sections: tuple[Section, ...] = SECTIONS) -> None:
    """The registry holds together: keys unique, `CHECKS` names registered sections that
    have a check, once each."""
    keys = [s.key for s in sections]
    if len(set(keys)) != len(keys):
        raise ValueError(f"a section is registered twice: {keys}")
    with_check = {s.key for s in sections if s.check is not None}
    if not set(CHECKS) <= with_check or len(set(CHECKS)) != len(CHECKS):
        raise ValueError(f"CHECKS must name registered sections with a check once: {CHECKS}")


def checked(sections: tuple[Section, ...] = SECTIONS) -> list[Section]:
    """The sections with a check, in the order they are checked: `CHECKS`, then the others
    in the order of `sections`."""
    by_key = {s.key: s for s in sections}
    named = [by_key[k] for k in CHECKS if k in by_key]
    return named + [s for s in sections if s.check is not None and s.key not in CHECKS]
