"""The registry of the loop's parts (sim/run/registry.py): the orders and what the parts offer
each other hold together, the loop builds and calls what it registers and names none of the
parts, and a part plugged in after the others comes after them in the columns and records."""

from __future__ import annotations

import ast
import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from sim.run.loop import Loop
from sim.run.parts.base import Part
from sim.run.registry import (
    COLUMNS,
    FINISH,
    PARTS,
    PartSpec,
    check,
    ordered,
    with_stage,
)
from sim.run.runner import run_scenario
from tests.conftest import ROOT, SCENARIOS, scenario_with, short_tank_test

PARTS_DIR = ROOT / "sim" / "run" / "parts"


def _part_classes() -> set[str]:
    """Every class defined in a module of sim/run/parts/ but the base."""
    names = set()
    for path in PARTS_DIR.glob("*.py"):
        if path.name in ("base.py", "__init__.py"):
            continue
        tree = ast.parse(path.read_text(encoding="utf-8"))
        names |= {n.name for n in tree.body if isinstance(n, ast.ClassDef)}
    return names


def test_the_loop_names_no_part():
    text = (ROOT / "sim" / "run" / "loop.py").read_text(encoding="utf-8")
    classes = _part_classes()
    assert {"ClearancePart", "WaterPart", "SurfacePart", "ControllerPart"} <= classes
    assert [c for c in classes if c in text] == []
    imported = {
        node.module
        for node in ast.walk(ast.parse(text))
        if isinstance(node, ast.ImportFrom) and node.module
    }
    assert {m for m in imported if m.startswith("sim.run.parts")} == {"sim.run.parts.base"}


def test_every_part_module_is_registered_once():
    modules = {p.stem for p in PARTS_DIR.glob("*.py")} - {"base", "__init__"}
    assert sorted(p.build.__module__.rsplit(".", 1)[-1] for p in PARTS) == sorted(modules)
    check()


@pytest.mark.parametrize(
    ("parts", "needle"),
    [
        # The navigation before the instruments it reads.
        (
            tuple(sorted(PARTS, key=lambda p: {"navigation": 0}.get(p.name, 1 + PARTS.index(p)))),
            re.escape("part 'navigation' needs ['instrument_models', 'instrument_residuals']"),
        ),
        ((*PARTS, PARTS[0]), "registered twice"),
        (tuple(p for p in PARTS if p.name != "commands"), "COLUMNS must name registered parts"),
        (tuple(p for p in PARTS if p.name != "water"), "FINISH must name registered parts"),
    ],
    ids=["needs-before-offers", "twice", "columns-unknown", "finish-unknown"],
)
def test_a_registry_that_does_not_hold_together_is_refused(parts, needle):
    with pytest.raises(ValueError, match=needle):
        check(parts)


def test_a_part_that_does_not_offer_what_it_declares_is_refused():
    silent = tuple(
        replace(p, build=lambda context: Part()) if p.name == "sensing" else p for p in PARTS
    )
    with pytest.raises(ValueError, match="part 'sensing' did not offer"):
        Loop([short_tank_test(0.5)], parts=silent)


def test_the_parts_a_batch_has_and_the_stages_the_loop_calls():
    """An open-loop run has no commands, instruments or navigation; the tank test has the
    commands and the instruments, with the stages each implements."""
    open_loop = Loop([scenario_with(SCENARIOS / "open_loop_cruise.toml", run={"duration_s": 0.5})])
    assert list(open_loop.parts) == ["clearance", "surface", "controller"]
    closed = Loop([short_tank_test(0.5)])
    assert list(closed.parts) == ["clearance", "sensing", "commands", "surface", "controller"]
    names = {id(p): n for n, p in closed.parts.items()}
    assert [names[id(p)] for p in with_stage(closed.parts, "command")] == ["commands"]
    assert [names[id(p)] for p in with_stage(closed.parts, "after_physics")] == ["clearance"]
    assert [names[id(p)] for p in with_stage(closed.parts, "restart")] == [
        "clearance",
        "sensing",
        "commands",
        "controller",
    ]
    assert [names[id(p)] for p in ordered(closed.parts, FINISH)] == [
        "clearance",
        "commands",
        "controller",
        "sensing",
        "surface",
    ]
    assert COLUMNS.index("commands") < COLUMNS.index("controller") < COLUMNS.index("sensing")


class _Marker(Part):
    """A part of its own: one column (the sample's index) and one record."""

    columns = ("marker",)

    def __init__(self, n: int) -> None:
        self.n, self.k = n, 0

    def begin(self, k, t):
        self.k = k

    def log(self):
        return np.full((self.n, 1), float(self.k))

    def finish(self, i, result):
        result.events = [*result.events]
        result.extra = {"marked": self.k}  # type: ignore[attr-defined]
        return result


def test_a_part_plugged_in_after_the_others_logs_after_them_and_changes_nothing_else():
    sc = short_tank_test(1.0)
    plain = run_scenario(sc)
    loop = Loop([sc], parts=(*PARTS, PartSpec("marker", lambda context: _Marker(context.n))))
    while not loop.done:
        loop.act(loop.control.controller(*loop.observe()))
    marked = loop.finish()[0]
    assert marked.columns == (*plain.columns, "marker")
    np.testing.assert_array_equal(marked.table[:, :-1], plain.table)
    np.testing.assert_array_equal(marked.table[:, -1], np.arange(len(plain.table)))
    assert marked.extra == {"marked": 10}  # type: ignore[attr-defined]


def test_the_registry_module_holds_the_order_the_docs_give():
    """docs/architecture.md names each registered part."""
    text = Path(ROOT / "docs" / "architecture.md").read_text(encoding="utf-8")
    assert "sim/run/registry.py" in text
    for p in PARTS:
        assert f"`{p.name}`" in text, p.name
