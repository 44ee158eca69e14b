"""Deferred imports (sim/lazy.py): `lazy_import` gives the module object at once and runs its
code on first use, once; an imported module is returned as it is; a missing one fails now."""

from __future__ import annotations

import sys
import types

import pytest

from sim.lazy import lazy_import


@pytest.fixture
def probe(tmp_path, monkeypatch):
    """A package `lazyprobe` with a submodule, each counting how often its code runs (in a
    list the test owns), importable from `tmp_path` and forgotten afterwards."""
    runs: list[str] = []
    counter = types.ModuleType("lazyprobe_runs")
    counter.runs = runs
    monkeypatch.setitem(sys.modules, "lazyprobe_runs", counter)
    pkg = tmp_path / "lazyprobe"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("import lazyprobe_runs\nlazyprobe_runs.runs.append('pkg')\n")
    (pkg / "sub.py").write_text(
        "import lazyprobe_runs\nlazyprobe_runs.runs.append('sub')\nVALUE = 42\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    yield runs
    for name in ("lazyprobe", "lazyprobe.sub"):
        sys.modules.pop(name, None)


def test_the_code_runs_on_first_attribute_access_and_only_once(probe):
    module = lazy_import("lazyprobe.sub")
    assert sys.modules["lazyprobe.sub"] is module
    assert "sub" not in probe  # bound, not run yet
    assert module.VALUE == 42
    assert module.VALUE == 42
    assert module.__name__ == "lazyprobe.sub"
    assert probe.count("sub") == 1
    # The parent package is in sys.modules too (finding the submodule runs it, once).
    assert "lazyprobe" in sys.modules and probe.count("pkg") == 1
    assert lazy_import("lazyprobe.sub") is module
    assert probe.count("sub") == 1


def test_an_imported_module_is_returned_as_it_is():
    import json

    assert lazy_import("json") is json


def test_a_missing_module_fails_at_once_naming_it():
    with pytest.raises(ModuleNotFoundError, match="no_such_module_for_lazy") as info:
        lazy_import("no_such_module_for_lazy")
    assert info.value.name == "no_such_module_for_lazy"
    assert "no_such_module_for_lazy" not in sys.modules
