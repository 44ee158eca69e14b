"""The fault study of docs/faults.md (sim/study/fault_study.py): the linear cost table the
docs print is the one computed, the measured table's integrated errors and its markdown."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from sim.study.fault_study import (
    CASES,
    Row,
    case_label,
    format_linear,
    format_measured,
    integrated_errors,
    linear_table,
)
from tests.conftest import ROOT


def test_the_linear_cost_table_in_the_docs_is_the_computed_one():
    text = (ROOT / "docs" / "faults.md").read_text()
    assert format_linear(linear_table()) in text


def test_case_labels():
    assert [case_label(c) for c in CASES[-2:]] == ["thruster 4 lost", "thruster 1 stuck at 4 rev/s"]
    assert (
        case_label({"thruster": 3, "kind": "degraded", "thrust_factor": 0.5})
        == "thruster 3 degraded"
    )


def test_the_linear_table_is_the_reconfigured_design_against_the_nominal_gain():
    rows = linear_table()
    assert [r["thruster"] for r in rows] == [1, 2, 3, 4]
    for r in rows:
        assert r["radius_reconfigured"] < 1.0
        assert r["x0_reconfigured"] <= r["x0_nominal"]  # optimal on the faulty plant
        assert r["trace_reconfigured"] > 0.0


def test_the_integrated_errors_are_the_trapezoid_over_the_window():
    """A synthetic result: the depth 0.1 m off for 2 s then on it, the heading 2 deg off:
    over [1, 5] s the depth error integrates to 0.1 x 1 + the half sample, the heading's to
    2 deg x 4 s."""
    t = np.round(np.arange(0.0, 6.01, 0.1), 9)
    z_cmd = np.full(t.size, 0.5)
    z = np.where(t < 2.0 - 1e-9, 0.6, 0.5)
    psi_cmd = np.full(t.size, 1.0)
    psi = psi_cmd + np.radians(2.0)
    columns = {"t": t, "z": z, "z_cmd": z_cmd, "psi": psi, "psi_cmd": psi_cmd}
    result = SimpleNamespace(column=lambda name: columns[name])
    depth, heading = integrated_errors(result, 1.0, window_s=4.0)
    assert depth == pytest.approx(0.1 * 0.9 + 0.5 * 0.1 * 0.1, abs=1e-12)
    assert heading == pytest.approx(8.0, abs=1e-9)


def test_the_measured_table_formats_as_markdown():
    rows = [Row("thruster 2 lost", 1.23456, 0.5, 12.345, 3.0)]
    assert (
        format_measured(rows).splitlines()[2] == "| thruster 2 lost | 1.235 | 0.500 | 12.3 | 3.0 |"
    )
