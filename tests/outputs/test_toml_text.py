"""TOML text (sim/outputs/toml_text.py): what `dumps` writes reads back to the same values,
floats bit for bit, tables after their parent's plain values; what it refuses."""

from __future__ import annotations

import tomllib

import numpy as np
import pytest

from sim.outputs.toml_text import dumps, value_text


def test_toml_text_reads_back_to_the_same_values():
    data = {
        "name": "x_00001",
        "extends": "../a b.toml",
        "vehicle": {"perturbations": {"damping": {"Z_w": -0.1 * 1.1, "M_q": 1e-05}}},
        "initial": {"psi_deg": 76.12345678901234},
        "surface": {"emergence": True},
        "run": {"seed": 3},
        "Q": {"u": {"value": 400.0, "unit": "(m/s)^-2", "source": 'a "quoted" source'}},
    }
    assert tomllib.loads(dumps(data, inline=("value", "unit", "source"))) == data


def test_every_float_reads_back_bit_for_bit():
    rng = np.random.default_rng(0)
    values = [float(x) for x in rng.normal(0, 1, 200)] + [1e-300, 5e-324, 1.0 / 3.0, -0.0, 1e22]
    back = tomllib.loads(dumps({"x": values}))["x"]
    assert [v.hex() for v in back] == [v.hex() for v in values]


def test_tables_come_after_the_plain_values_of_their_parent():
    text = dumps({"b": {"c": 1}, "a": 2, "d": {"e": {"f": True}}})
    assert text == "a = 2\n\n[b]\nc = 1\n\n[d.e]\nf = true\n"
    assert dumps({"odd key": "x y", "k": [1, 2.5, "s"]}) == '"odd key" = "x y"\nk = [1, 2.5, "s"]\n'


@pytest.mark.parametrize(
    ("value", "text"),
    [
        (True, "true"),
        (3, "3"),
        (0.1, "0.1"),
        ('a "b"', '"a \\"b\\""'),
        ((1, 2), "[1, 2]"),
        ({"x": 1}, "{ x = 1 }"),
    ],
)
def test_one_value(value, text):
    assert value_text(value) == text


def test_what_toml_files_here_do_not_hold():
    for bad in (float("nan"), float("inf")):
        with pytest.raises(ValueError, match="finite numbers only"):
            value_text(bad)
    with pytest.raises(TypeError, match="cannot write NoneType as TOML"):
        value_text(None)
