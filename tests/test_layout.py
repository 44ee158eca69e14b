"""tests/ mirrors the source: every module of `sim/` and `controllers/` has its test file at
the mirrored path (`sim/run/loop.py` -> `tests/run/test_loop.py`, `controllers/lq.py` ->
`tests/controllers/test_lq.py`, `sim/errors.py` -> `tests/test_errors.py`), and that file holds
tests (a `test_` function). Package files (`__init__.py`) and `__main__.py` entry points are
not modules with behaviour of their own; nothing else is exempt."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("sim", "controllers")
# Not modules with tests of their own: a package's __init__ (its re-exports are tested
# through the modules they come from, and sim/__init__.py's lazy API by
# tests/test_architecture.py) and `python -m` entry points (tests/cli/ runs the commands).
NOT_MODULES = frozenset({"__init__.py", "__main__.py"})


def modules() -> list[Path]:
    """Every module of the packages, relative to the repository."""
    return sorted(
        p.relative_to(ROOT)
        for pkg in PACKAGES
        for p in (ROOT / pkg).rglob("*.py")
        if p.name not in NOT_MODULES
    )


def mirrored_path(module: Path) -> Path:
    """The mirrored test file: `sim/` is dropped (its modules are the simulator), a
    `controllers/` module keeps its package's folder."""
    parts = module.parts[1:] if module.parts[0] == "sim" else module.parts
    return Path("tests", *parts[:-1], f"test_{parts[-1]}")


def _tests_in(path: Path) -> list[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    return [
        node.name
        for node in ast.walk(tree)
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef)
        and node.name.startswith("test_")
    ]


def test_every_module_has_a_test_file_with_tests():
    missing, empty = [], []
    for module in modules():
        target = ROOT / mirrored_path(module)
        if not target.is_file():
            missing.append(f"{module}: no {mirrored_path(module)}")
        elif not _tests_in(target):
            empty.append(f"{module}: {mirrored_path(module)} has no test_ function")
    assert not missing and not empty, "\n".join(missing + empty)


def test_every_test_folder_is_a_package():
    """The mirrored folders hold an __init__.py, so that two test files of one name in two
    folders (tests/dynamics/test_faults.py, tests/run/parts/test_faults.py) are two modules."""
    folders = {(ROOT / mirrored_path(m)).parent for m in modules()}
    assert not [f for f in folders if not (f / "__init__.py").is_file()]


@pytest.mark.parametrize(
    ("module", "expected"),
    [
        ("sim/errors.py", "tests/test_errors.py"),
        ("sim/run/loop.py", "tests/run/test_loop.py"),
        ("sim/run/parts/water.py", "tests/run/parts/test_water.py"),
        ("sim/study/sweep/drive.py", "tests/study/sweep/test_drive.py"),
        ("sim/outputs/recording/write.py", "tests/outputs/recording/test_write.py"),
        ("controllers/lq.py", "tests/controllers/test_lq.py"),
    ],
)
def test_the_mirror_itself(module, expected):
    """The rule on known cases, so that a broken mapping cannot pass everything."""
    assert mirrored_path(Path(module)) == Path(expected)


def test_the_module_list_is_the_source_tree():
    found = {str(m) for m in modules()}
    assert {"sim/api.py", "sim/run/loop.py", "controllers/servo.py"} <= found
    assert not any(m.endswith(("__init__.py", "__main__.py")) for m in found)
    assert "sim/world/native/__init__.py" not in found
