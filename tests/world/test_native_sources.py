"""The native sources keep the layering the Python side has: the force law
(sim/dynamics/native/) knows nothing of MuJoCo, the plugin's glue (sim/world/native/) reads
generated headers that are current, and the plugin's load refuses exactly the coefficients
the Python schema refuses (one table of ranges, sim/dynamics/params.py::limit_of, mirrored in
sim/world/native/limits.h)."""

from __future__ import annotations

import math
import re
from pathlib import Path

import mujoco
import numpy as np
import pytest
from pydantic import ValidationError

from sim.dynamics.params import limit_of
from sim.world import plugin
from tests.conftest import ROOT, VEHICLE_XML

LAW_SOURCES = sorted((ROOT / "sim" / "dynamics" / "native").glob("*.[ch]"))
# `#include <mujoco/...>`, or any MuJoCo type or function (mjModel, mjtNum, mj_step, mju_...).
_MUJOCO = re.compile(r"#\s*include\s*[<\"]mujoco|\bmj[A-Za-z]*_\w+|\bmj(?:Model|Data|tNum|pPlugin)")


def _code(text: str) -> str:
    """C source without its comments and string literals (their words are not code)."""
    text = re.sub(r"/\*.*?\*/", " ", text, flags=re.DOTALL)
    text = re.sub(r"//[^\n]*", " ", text)
    return re.sub(r'"(?:\\.|[^"\\])*"', '""', text)


def test_the_force_law_sources_know_nothing_of_mujoco():
    assert len(LAW_SOURCES) >= 4  # law.h, hydro.c, surface.c, current.c
    found = {
        str(p.relative_to(ROOT)): _MUJOCO.findall(_code(p.read_text(encoding="utf-8")))
        for p in LAW_SOURCES
    }
    assert not {k: v for k, v in found.items() if v}


def test_the_law_sources_are_built_from_the_glue_only():
    """The glue includes the law (law.h), never the other way round."""
    for p in LAW_SOURCES:
        includes = re.findall(r'#\s*include\s*"([^"]+)"', p.read_text(encoding="utf-8"))
        assert all(Path(i).name in {q.name for q in LAW_SOURCES} for i in includes), (p, includes)
    glue = (ROOT / "sim" / "world" / "native" / "plugin.h").read_text(encoding="utf-8")
    glue += (ROOT / "sim" / "world" / "native" / "config.c").read_text(encoding="utf-8")
    assert "law.h" in glue


def test_the_limits_header_is_the_python_table():
    """sim/world/native/limits.h is generated (`python -m sim.world.plugin`) and current."""
    assert plugin.LIMITS_HEADER.read_text(encoding="utf-8") == plugin.limits_header()


def _limited() -> list[tuple[str, str]]:
    params = plugin._default_params()
    out = []
    for section in plugin._VEHICLE_SECTIONS:
        for key, value in getattr(params, section).model_dump().items():
            if isinstance(value, float):
                out.append((section, key))
    return out


LIMITED = _limited()


def _python_range_error(section: str, key: str, value: float) -> bool:
    """Whether the schema refuses this value of the coefficient on its own (its range; the
    rules between coefficients, n_min < n_max or the inertia's triangle inequality, are
    another matter)."""
    current = getattr(plugin._default_params(), section)
    try:
        type(current).model_validate({**current.model_dump(), key: value})
    except ValidationError as exc:
        return any(e["loc"] == (key,) for e in exc.errors())
    return False


def _plugin_range_error(section: str, key: str, value: float) -> str | None:
    """The plugin's load error for this coefficient's range, if it gives one."""
    name = f"{plugin.PREFIX}{section}.{key}"
    spec = mujoco.MjSpec.from_file(str(VEHICLE_XML))
    plugin.add_hydrodynamics(spec, plugin._default_params())
    spec.numeric(name).data = [value]
    try:
        spec.compile()
    except ValueError as exc:
        if f"numeric '{name}' = " in str(exc) and "is outside" in str(exc):
            return str(exc)
    return None


def test_every_scalar_coefficient_has_a_range_in_the_header():
    header = plugin.LIMITS_HEADER.read_text(encoding="utf-8")
    assert len(LIMITED) > 50
    for section, key in LIMITED:
        lo, hi = limit_of(section, key)
        assert f'X("{plugin.PREFIX}{section}.{key}", {lo!r}, {hi!r})' in header


@pytest.mark.parametrize(("section", "key"), LIMITED, ids=[f"{s}.{k}" for s, k in LIMITED])
def test_the_plugin_refuses_exactly_what_python_refuses(section, key):
    """At each bound neither refuses the value for its range; one double beyond it both do
    (a `>` for `>=` in C, a bound written with too few digits, or a table out of date fails
    here)."""
    lo, hi = limit_of(section, key)
    for bound, beyond in ((lo, math.nextafter(lo, -math.inf)), (hi, math.nextafter(hi, math.inf))):
        assert not _python_range_error(section, key, bound)
        assert _plugin_range_error(section, key, bound) is None
        assert _python_range_error(section, key, beyond)
        assert _plugin_range_error(section, key, beyond) is not None, (section, key, beyond)


# The rules between coefficients that the law needs, each as the Python schema states it,
# with values that break it: the plugin's load must refuse them too.
CROSS_RULES = {
    "n_min below n_max": ("thrust", {"n_min": 5.2, "n_max": 5.2}, "must be below"),
    "u_low not above u0": ("thrust", {"u_low": 2.5, "u0": 2.0}, "must not exceed"),
    "sign_N is +-1": ("thrust", {"sign_N": (1.0, -1.0, 0.5, -1.0)}, "must be -1 or 1"),
    "sign_M is +-1": ("thrust", {"sign_M": (-1.0, -1.0, 1.0, 2.0)}, "must be -1 or 1"),
}


@pytest.mark.parametrize(("section", "values", "c_words"), CROSS_RULES.values(), ids=CROSS_RULES)
def test_the_plugin_refuses_what_the_rules_between_coefficients_refuse(section, values, c_words):
    current = getattr(plugin._default_params(), section)
    with pytest.raises(ValidationError):
        type(current).model_validate({**current.model_dump(), **values})
    spec = mujoco.MjSpec.from_file(str(VEHICLE_XML))
    plugin.add_hydrodynamics(spec, plugin._default_params())
    for key, value in values.items():
        spec.numeric(f"{plugin.PREFIX}{section}.{key}").data = list(np.atleast_1d(value))
    with pytest.raises(ValueError, match=c_words):
        spec.compile()
