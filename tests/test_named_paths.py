"""Every path of the project that the README, the docs, the models' README, a C comment, a
comment of a data file (models/, scenarios/, .ci/run) or a Python docstring or comment names
exists: `sim/…`, `controllers/…`, `tests/…`, `scenarios/…`, `models/…`, `benchmarks/…` and
`docs/…` files and folders,
`file.py::Name` (and `::Name.attr`) definitions, and dotted modules such as
`sim.world.plugin.load_library`. A moved or renamed module breaks this test, not a reader."""

from __future__ import annotations

import ast
import functools
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

# Where names are read: prose, the C sources and every Python file of the project.
_TEXT_FILES = [
    ROOT / "README.md",
    *sorted((ROOT / "docs").glob("*.md")),
    *sorted((ROOT / "models").glob("*.md")),
    *sorted((ROOT / "sim").rglob("*.md")),
]
_C_FILES = sorted((ROOT / "sim").rglob("*.[ch]"))
# Data files whose comments cite tests and docs (a provenance "tests/... checks it").
_DATA_FILES = [
    *sorted((ROOT / "models").glob("*.toml")),
    *sorted((ROOT / "models").glob("*.xml")),
    *sorted((ROOT / "scenarios").glob("*.toml")),
    ROOT / ".ci" / "run",
    ROOT / "pyproject.toml",
]
_PY_FILES = sorted(
    p
    for folder in ("sim", "controllers", "tests", "benchmarks")
    for p in (ROOT / folder).rglob("*.py")
)

# `sim/world/plugin.py::add_hydrodynamics`, `sim/run/`, `controllers/lq.py`.
_PATH = re.compile(
    r"(?<![\w./-])((?:sim|controllers|tests|scenarios|models|benchmarks|docs)/"
    r"[A-Za-z0-9_./-]*[A-Za-z0-9_/])"
    r"(?:::([A-Za-z_][A-Za-z0-9_]*(?:\.[A-Za-z_][A-Za-z0-9_]*)*))?(?![\w/-])"
)
# `sim.world.plugin.load_library`, `controllers.lq.lq_step`.
_DOTTED = re.compile(r"(?<![\w./-])((?:sim|controllers)(?:\.[A-Za-z_][A-Za-z0-9_]*)+)")


def _modules() -> set[str]:
    out = set()
    for p in _PY_FILES:
        rel = p.relative_to(ROOT).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__":
            parts.pop()
        out.add(".".join(parts))
    return out


# A package that re-exports another module's `__all__` lazily, by a module `__getattr__`: its
# names are that list (sim/__init__.py, the API of sim/api.py).
_LAZY_REEXPORTS = {ROOT / "sim" / "__init__.py": ROOT / "sim" / "api.py"}


def _literal_all(path: Path) -> list[str]:
    """The names of a module's `__all__ = [...]`."""
    for node in ast.parse(path.read_text(encoding="utf-8")).body:
        if isinstance(node, ast.Assign) and any(
            isinstance(t, ast.Name) and t.id == "__all__" for t in node.targets
        ):
            assert isinstance(node.value, ast.List | ast.Tuple), path
            return [e.value for e in node.value.elts if isinstance(e, ast.Constant)]
    return []


@functools.cache
def _definitions(path: Path) -> dict[str, set[str]]:
    """Top-level names of a Python file, and each class's attributes and methods."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    names: dict[str, set[str]] = {}

    def members(cls: ast.ClassDef) -> set[str]:
        out = set()
        for node in cls.body:
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
                out.add(node.name)
            elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
                out.add(node.target.id)
            elif isinstance(node, ast.Assign):
                out |= {t.id for t in node.targets if isinstance(t, ast.Name)}
        for node in ast.walk(cls):  # self.x = ... in methods
            if isinstance(node, ast.Attribute) and isinstance(node.ctx, ast.Store):
                out.add(node.attr)
            # object.__setattr__(self, "x", ...) in a frozen dataclass's __post_init__
            if (
                isinstance(node, ast.Call)
                and ast.unparse(node.func) == "object.__setattr__"
                and len(node.args) >= 2
                and isinstance(node.args[1], ast.Constant)
            ):
                out.add(str(node.args[1].value))
        return out

    for node in tree.body:
        if isinstance(node, ast.ClassDef):
            names[node.name] = members(node)
        elif isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            names[node.name] = set()
        elif isinstance(node, ast.Assign | ast.AnnAssign):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            for t in targets:
                if isinstance(t, ast.Name):
                    names[t.id] = set()
            # `__all__ = [...]`: the names a package re-exports lazily (sim/__init__.py).
            if any(isinstance(t, ast.Name) and t.id == "__all__" for t in targets):
                value = node.value
                if isinstance(value, ast.List | ast.Tuple):
                    for elt in value.elts:
                        if isinstance(elt, ast.Constant) and isinstance(elt.value, str):
                            names[elt.value] = set()
        elif isinstance(node, ast.ImportFrom):  # a re-export is a name of the module too
            for a in node.names:
                names[a.asname or a.name] = set()
        elif isinstance(node, ast.Import):
            for a in node.names:
                names[(a.asname or a.name).split(".")[0]] = set()
    if path in _LAZY_REEXPORTS:
        source = _LAZY_REEXPORTS[path]
        names.update({n: _definitions(source).get(n, set()) for n in _literal_all(source)})
    return names


def _has(path: Path, dotted: str) -> bool:
    names = _definitions(path)
    head, _, rest = dotted.partition(".")
    if head not in names:
        return False
    return not rest or rest.split(".")[0] in names[head]


# Files the reader makes by following a page (`scenarios/my_lqg.toml` of the tutorial).
_READERS_OWN = re.compile(r"/my_[^/]*$")


def _check_path(text: str, name: str | None) -> str | None:
    rel = text.rstrip(".")
    if _READERS_OWN.search(rel):
        return None
    target = ROOT / rel
    if not target.exists():
        return f"{rel}: no such file or folder"
    if name is not None:
        if target.suffix != ".py":
            return f"{rel}::{name}: only Python files have definitions to name"
        if not _has(target, name):
            return f"{rel}::{name}: not defined there"
    return None


def _check_dotted(text: str, modules: set[str]) -> str | None:
    parts = text.split(".")
    for k in range(len(parts), 0, -1):
        module = ".".join(parts[:k])
        if module in modules:
            rest = parts[k:]
            if not rest:
                return None
            path = ROOT / Path(*module.split("."))
            path = path / "__init__.py" if path.is_dir() else path.with_suffix(".py")
            if _has(path, ".".join(rest[:2])):
                return None
            if k + 1 == len(parts) and (path.parent / rest[0]).with_suffix(".py").exists():
                return None
            return f"{text}: {module} defines no {'.'.join(rest[:2])}"
    return f"{text}: no such module"


def _problems(path: Path, text: str, modules: set[str]) -> list[str]:
    out = []
    for m in _PATH.finditer(text):
        problem = _check_path(m.group(1), m.group(2))
        if problem:
            out.append(f"{path.relative_to(ROOT)}: {problem}")
    for m in _DOTTED.finditer(text):
        dotted = m.group(1).rstrip(".")
        if dotted.endswith((".py", ".toml", ".md", ".c", ".h")):
            continue
        problem = _check_dotted(dotted, modules)
        if problem:
            out.append(f"{path.relative_to(ROOT)}: {problem}")
    return out


def _python_prose(path: Path) -> str:
    """The docstrings and comments of a Python file (not its code: imports are checked by
    running them)."""
    source = path.read_text(encoding="utf-8")
    parts = [line.split("#", 1)[1] for line in source.splitlines() if "#" in line]
    tree = ast.parse(source)
    for node in ast.walk(tree):
        if isinstance(node, ast.Module | ast.ClassDef | ast.FunctionDef | ast.AsyncFunctionDef):
            doc = ast.get_docstring(node, clean=False)
            if doc:
                parts.append(doc)
    return "\n".join(parts)


def test_every_named_path_exists():
    modules = _modules()
    problems = []
    for path in _TEXT_FILES + _C_FILES + _DATA_FILES:
        problems += _problems(path, path.read_text(encoding="utf-8"), modules)
    for path in _PY_FILES:
        problems += _problems(path, _python_prose(path), modules)
    assert not problems, "\n".join(sorted(set(problems)))


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("see sim/world/plugin.py::add_hydrodynamics", True),
        ("see sim/world/plugin.py::no_such_function", False),
        ("see sim/world/python_physics.py::AUVPhysics._inject", True),
        ("see sim/world/python_physics.py::AUVPhysics.no_such", False),
        ("the folder sim/run/ holds one run", True),
        ("sim/physics.py is gone", False),
        ("`sim.world.plugin.load_library()`", True),
        ("`sim.run.perturbed.run_scenarios`", False),
        ("`controllers.lq.lq_step`", True),
        ("asserted in tests/e2e/test_lq_tank_test.py", True),
        ("asserted in tests/test_lq_tank_test.py", False),
        ("see docs/sweeps.md and scenarios/tank_test.toml", True),
        ("see models/nowhere.toml", False),
        ("`sim.run_scenario` (the API, re-exported lazily)", True),
        ("`sim.np` is not the API", False),
    ],
)
def test_the_check_itself(text, expected):
    """The checker on known cases, so that a broken pattern cannot pass everything."""
    assert (not _problems(ROOT / "README.md", text, _modules())) is expected
