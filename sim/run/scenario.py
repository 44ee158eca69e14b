"""Scenario files (TOML) as validated, typed objects (docs/scenarios.md).

A scenario is data: which vehicle, in which basin, where it starts, what drives it (an
open-loop propeller schedule, or the LQ controller with a command schedule and optional
waypoints), which surface effects are on, whether the water moves (`[current]`), how long
it runs and which clearance margins `auvsim check` holds it to. Units are in the key names
(`depth_m`, `heading_deg`). Unknown keys, wrong types, non-finite numbers, impossible values
and times out of order are `InputError`s naming the file and the key; `parse_scenario`
raises nothing else, for any TOML-like input (tests/run/test_scenario_fuzz.py). Paths are
relative to the scenario file.

`extends = "other.toml"` makes a scenario a variant of another (which must be valid on its
own): tables merge key by key, and any other value (numbers, strings, arrays such as
`[[commands]]`) replaces the base's. Checks that need the vehicle and its MJCF (the initial
pose against the basin's walls) run when the run is built (`sim.run.setup.check_initial_pose`).

Each section's model, and its checks that span the scenario, are in its own module of
`sim/run/sections/`; this module composes the registered sections (sim/run/sections/
registry.py) into the `Scenario`, naming none of them, runs their checks in the registry's
order, and loads and merges the files.
"""

# pydantic copies a field's mutable default for each instance; ruff knows that only of a
# direct BaseModel subclass, and `Table` is imported from sim/run/sections/base.py.
# ruff: noqa: RUF012

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any, Literal

from pydantic import ConfigDict, Field, PrivateAttr, ValidationError, create_model

from sim.errors import InputError, shown_path
from sim.run.sections.base import Table
from sim.run.sections.registry import SECTIONS, checked
from sim.run.sections.registry import check as check_registry
from sim.tomlfile import check_depth, input_error_from, read_toml
from sim.world.tank import Tank, make_tank

# How many levels of `extends` a scenario may have: the file the user gives extends a base,
# which may extend another, up to this many (a cycle is an error before this is reached).
_MAX_EXTENDS_DEPTH = 8
# Keys the parser sets, not the file.
_RESERVED = ("path", "raw", "bases", "dropped", "given_as")


class _TooDeep(Exception):
    """An `extends` past `_MAX_EXTENDS_DEPTH`, found in a base: the scenario the user gave
    (the chain's first file) is the one to blame, so it travels up to there."""


class _Head(Table):
    """The scenario's own keys, before its sections: which schema, its name and what it
    extends."""

    schema_: Literal["auvsim.scenario/1"] = Field(alias="schema", default="auvsim.scenario/1")
    name: str = Field(min_length=1, max_length=200, pattern=r"^[A-Za-z0-9_.-]+$")
    description: str = ""
    extends: str | None = None

    model_config = ConfigDict(extra="forbid", frozen=True, populate_by_name=True)


check_registry()
# Every registered section a field, in the registry's order (sim/run/sections/registry.py).
_Sections = create_model(
    "_Sections",
    __base__=_Head,
    **{s.key: (s.annotation, s.default) for s in SECTIONS},
)


class Scenario(_Sections):  # type: ignore[misc,valid-type]  # its fields are the registry's
    """A validated scenario; `path` is the file it came from. Its sections are attributes
    named by their keys (`sc.run`, `sc.controller`: sim/run/sections/registry.py)."""

    # Set by the parser, not by the file: where it came from and the merged content.
    path: str = ""
    raw: dict[str, Any] = {}
    bases: list[str] = []
    # What it inherits but leaves out: its base's statements and commands past its own end.
    dropped: list[str] = []
    # The sections the file gave under another name (a section's `alias`), by their key.
    given_as: dict[str, str] = {}

    _basin: Tank | None = PrivateAttr(default=None)

    def resolve(self, relative: str) -> Path:
        """A path of the scenario, relative to the scenario file."""
        p = Path(relative)
        return p if p.is_absolute() else (Path(self.path).parent / p)

    @property
    def basin(self) -> Tank:
        """The validated basin (or open water) of this scenario, built once at parse."""
        if self._basin is None:
            self._basin = make_tank(self.tank.model_dump(exclude_none=True), source=self.path)
        return self._basin


_DRIVERS = tuple(s.key for s in SECTIONS if s.driver)


def _cross_checks(sc: Scenario, path: Path) -> None:
    """Checks that span sections, each naming its key: exactly one driver, then each
    section's own (its module's `check`, in the registry's order of checks)."""
    tank = sc.basin
    given = [key for key in _DRIVERS if getattr(sc, key) is not None]
    if len(given) != 1:
        raise InputError(
            path,
            _DRIVERS[-1],
            "give exactly one driver: " + " or ".join(f"[{k}]" for k in _DRIVERS),
        )
    for section in checked():
        section.check(sc, path, tank)


def deep_merge(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    """Tables merge key by key; any other value replaces the base's (the rule of `extends`)."""
    out = dict(base)
    for key, value in over.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = deep_merge(out[key], value)
        else:
            out[key] = value
    return out


def _absolute_paths(scenario: Scenario) -> dict[str, Any]:
    """The scenario's merged content with its relative path values made absolute against its
    file's folder (each section's `paths`, and what its `rebase` makes absolute)."""
    folder = Path(scenario.path).parent
    out = dict(scenario.raw)
    for section in SECTIONS:
        table = out.get(section.key)
        if not isinstance(table, dict):
            continue
        for key in section.paths:
            if isinstance(table.get(key), str) and not Path(table[key]).is_absolute():
                table = {**table, key: str(folder / table[key])}
        if section.rebase is not None:
            table = section.rebase(getattr(scenario, section.key), table, folder)
        out[section.key] = table
    return out


def standalone_content(scenario: Scenario) -> dict[str, Any]:
    """The scenario's merged content, its relative paths made absolute, without `extends`: a
    table that parses, from any path, to the same scenario. It is what a variant that
    `extends` the scenario's file merges its own tables into."""
    data = _absolute_paths(scenario)
    data.pop("extends", None)
    return data


def with_overrides(scenario: Scenario, overrides: Mapping[str, Any]) -> Scenario:
    """The scenario with `overrides` merged into its tables as a scenario that `extends` it
    would merge them (tables key by key; any other value replaced), validated again."""
    content = deep_merge(standalone_content(scenario), dict(overrides))
    # As a variant file: what it inherits past a shortened run's end is left out.
    content, dropped = _drop_inherited_after_end(dict(overrides), content, scenario.path)
    path = Path(scenario.path)
    try:
        check_depth(content, path)
        return _parse(content, path, (path.resolve(),), (*scenario.dropped, *dropped))
    except RecursionError:
        raise InputError(path, None, "nested too deeply") from None


def _with_base(
    data: dict[str, Any], path: Path, chain: tuple[Path, ...]
) -> tuple[dict[str, Any], list[str]]:
    """Resolve `extends`: the base scenario's content merged under `data`."""
    ext = data.get("extends")
    if ext is None:
        return data, []
    if not isinstance(ext, str) or not ext.endswith(".toml"):
        raise InputError(path, "extends", "must be the path of a .toml scenario file")
    if "name" not in data:
        raise InputError(path, "name", "missing: a scenario that extends another needs a name")
    base_path = Path(ext) if Path(ext).is_absolute() else path.parent / ext
    try:
        resolved = base_path.resolve()
        is_file = base_path.is_file()
    except (OSError, RuntimeError, ValueError):
        raise InputError(path, "extends", f"cannot read {ext!r}") from None
    if resolved in chain:
        raise InputError(path, "extends", f"{ext!r} extends itself (a cycle)")
    # `chain` holds this file and those that extend it: this `extends` is level len(chain).
    if len(chain) > _MAX_EXTENDS_DEPTH:
        raise _TooDeep(
            f"more than {_MAX_EXTENDS_DEPTH} levels of extends (level {len(chain)}: "
            f"{shown_path(path)} extends {ext!r})"
        )
    if not is_file:
        raise InputError(path, "extends", f"scenario file {ext!r} not found")
    try:
        base = _parse(read_toml(base_path, what="scenario file"), base_path, (*chain, resolved))
    except _TooDeep as exc:
        if len(chain) > 1:
            raise
        raise InputError(path, "extends", str(exc)) from None
    base_raw = _absolute_paths(base)
    base_raw.pop("extends", None)
    over = {k: v for k, v in data.items() if k != "extends"}
    return {**deep_merge(base_raw, over), "extends": ext}, [str(base_path), *base.bases]


def _parse(
    data: Any, path: Path, chain: tuple[Path, ...], dropped: tuple[str, ...] = ()
) -> Scenario:
    if not isinstance(data, dict):
        raise InputError(path, None, "a scenario must be a TOML table")
    for reserved in _RESERVED:
        if reserved in data:
            raise InputError(path, reserved, "unknown key")
    if not all(isinstance(k, str) for k in data):
        raise InputError(path, None, "keys must be strings")
    merged, bases = _with_base(data, path, chain)
    data, merged, given_as = _aliases_as_keys(data, merged, path)
    left_out = list(dropped)
    if bases:
        merged, more = _drop_inherited_after_end(data, merged, bases[0])
        left_out += more
    # The merged content as the file gives it: its sections under the names it used.
    raw = {given_as.get(k, k): v for k, v in merged.items()}
    try:
        sc = Scenario.model_validate(
            {
                **merged,
                "path": str(path),
                "raw": raw,
                "bases": bases,
                "dropped": [_as_given(d, given_as) for d in left_out],
                "given_as": given_as,
            }
        )
    except ValidationError as exc:
        raise _renamed(input_error_from(exc, path), given_as) from None
    try:
        _cross_checks(sc, path)
    except InputError as exc:
        raise _renamed(exc, given_as) from None
    return sc


def _aliases_as_keys(
    data: dict[str, Any], merged: dict[str, Any], path: Path
) -> tuple[dict[str, Any], dict[str, Any], dict[str, str]]:
    """The sections given under their `alias` parsed under their key, with which they were."""
    given_as: dict[str, str] = {}
    for section in SECTIONS:
        alias = section.alias
        if alias is None or alias not in merged:
            continue
        if section.key in merged:
            raise InputError(path, alias, f"give [{alias}] or [{section.key}], not both")
        given_as[section.key] = alias
    if not given_as:
        return data, merged, given_as

    def moved(table: dict[str, Any]) -> dict[str, Any]:
        out = dict(table)
        for key, alias in given_as.items():
            if alias in out:
                out[key] = out.pop(alias)
        return out

    return moved(data), moved(merged), given_as


def _as_given(text: str, given_as: dict[str, str]) -> str:
    for key, alias in given_as.items():
        text = text.replace(key, alias)
    return text


def _renamed(exc: InputError, given_as: dict[str, str]) -> InputError:
    """The error naming the section as the file gave it."""
    for key, alias in given_as.items():
        if exc.key is not None and (exc.key == key or exc.key.startswith(key + "[")):
            return InputError(exc.file, alias + exc.key[len(key) :], exc.detail)
    return exc


def _drop_inherited_after_end(
    data: dict[str, Any], merged: dict[str, Any], base: str
) -> tuple[dict[str, Any], list[str]]:
    """A variant that shortens its base's run keeps what still fits: what it inherits (its
    own file does not give it) that lies after its end is left out by each section's
    `past_end` (the statements and commands after it, a surface margin that would apply only
    after it), each named in the list returned. What the variant's own file gives after its
    end stays an error (`_cross_checks`)."""
    run = merged.get("run")
    duration = run.get("duration_s") if isinstance(run, dict) else None
    if not isinstance(duration, int | float) or isinstance(duration, bool):
        return merged, []
    where = Path(base).name
    out, dropped = dict(merged), []
    for section in SECTIONS:
        # A file may name the section by its alias ([[statements]] for paper_checks).
        names = [n for n in (section.key, section.alias) if n is not None and n in merged]
        if section.past_end is None or not names:
            continue
        for name in names:
            kept, said = section.past_end(data.get(name), merged[name], duration, where, name)
            out[name] = kept
            dropped += said
    return out, dropped


def parse_scenario(data: dict[str, Any], path: str | Path) -> Scenario:
    """Validate an already-parsed scenario table; errors name `path` and the key.

    Any input gives either a `Scenario` or an `InputError`, never another exception."""
    path = Path(path)
    try:
        check_depth(data, path)
        return _parse(data, path, (path.resolve(),))
    except InputError:
        raise
    except RecursionError:
        raise InputError(path, None, "nested too deeply") from None


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file."""
    return parse_scenario(read_toml(path, what="scenario file"), path)
