"""Reading TOML files and turning validation failures into one-line `InputError`s.

Every data file and scenario is read by `read_toml`, which refuses what it cannot read in
bounded work: a file that is not a regular file (a directory, a device, a FIFO), a file over
`MAX_TOML_BYTES`, and TOML nested deeper than `MAX_TOML_DEPTH` tables and arrays. The value
types below are the data files' numbers and flags: TOML has real types, so a bool or a string
is never a number and a number never a bool (pydantic's strict mode; an integer is a valid
float).
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
import os
import stat
import time
import tomllib
from collections.abc import Callable, Hashable, Mapping
from pathlib import Path
from typing import Annotated, Any, TypeVar

from pydantic import AfterValidator, BaseModel, Field, StrictBool, StrictInt, ValidationError

from sim.errors import InputError

M = TypeVar("M", bound=BaseModel)
R = TypeVar("R")

# The largest TOML file read (bytes): the shipped files are under 10 kB; a larger one is not a
# hand-written scenario or coefficient file, and reading it whole would cost unbounded memory.
MAX_TOML_BYTES = 1 << 20
# The deepest nesting of tables and arrays accepted (the shipped files nest 4 deep, as in
# `vehicle.overrides.rigid_body.m`); deeper TOML would exhaust tomllib's recursion.
MAX_TOML_DEPTH = 16

# A finite number; an integer is accepted, a bool or a string is not.
Number = Annotated[float, Field(strict=True, allow_inf_nan=False)]
PositiveNumber = Annotated[Number, Field(gt=0.0)]
NonNegativeNumber = Annotated[Number, Field(ge=0.0)]
# A true/false flag: 0, 1 and "true" are not flags.
Flag = StrictBool
# A whole number: 2.0 and True are not counts.
Count = StrictInt


def within(lo: float, hi: float, why: str) -> AfterValidator:
    """A validator of a number in [lo, hi]; its message gives the range and `why`."""

    def check(value: float) -> float:
        if not lo <= value <= hi:
            raise ValueError(f"must be within [{lo:g}, {hi:g}] {why}")
        return value

    return AfterValidator(check)


def _is_sign(value: int) -> int:
    if value not in (-1, 1):
        raise ValueError("must be -1 or 1")
    return value


# -1 or 1 as an integer (True and 1.0 are not signs).
Sign = Annotated[StrictInt, AfterValidator(_is_sign)]


def nesting_depth(data: Any) -> int:
    """How deeply tables and arrays nest in `data` (a scalar is 0, `{"a": 1}` is 1)."""
    deepest, stack = 0, [(data, 1)]
    while stack:
        node, depth = stack.pop()
        if isinstance(node, dict):
            children = node.values()
        elif isinstance(node, list | tuple):
            children = node
        else:
            continue
        deepest = max(deepest, depth)
        if depth > MAX_TOML_DEPTH:  # deep enough to refuse: stop looking
            break
        stack.extend((child, depth + 1) for child in children)
    return deepest


def check_depth(data: Any, path: str | Path) -> None:
    """An `InputError` naming `path` if `data` nests deeper than `MAX_TOML_DEPTH`."""
    if nesting_depth(data) > MAX_TOML_DEPTH:
        raise InputError(path, None, f"tables and arrays nest deeper than {MAX_TOML_DEPTH} levels")


def regular_file(path: str | Path, *, what: str = "file") -> os.stat_result:
    """The stat of `path`, a regular file: a missing file, one that cannot be looked at and one
    that is not a regular file (a directory, a device, a FIFO) are `InputError`s naming it."""
    path = Path(path)
    try:
        info = path.stat()
    except FileNotFoundError:
        raise InputError(path, None, f"{what} not found") from None
    except (OSError, ValueError) as exc:
        raise InputError(path, None, f"cannot read {what}: {exc.__class__.__name__}") from None
    if stat.S_ISDIR(info.st_mode):
        raise InputError(path, None, f"is a directory, not a {what}")
    if not stat.S_ISREG(info.st_mode):
        raise InputError(path, None, "is not a regular file (a device, FIFO or socket)")
    return info


def read_toml(path: str | Path, *, what: str = "file") -> dict[str, Any]:
    """Parse a TOML file. A missing file, one that is not a regular file (a directory, a device,
    a FIFO), one over `MAX_TOML_BYTES`, text that is not UTF-8, malformed TOML and TOML nested
    deeper than `MAX_TOML_DEPTH` are `InputError`s naming the file."""
    path = Path(path)
    # stat first: opening a FIFO would block, and reading a device would never end.
    info = regular_file(path, what=what)
    too_big = f"is over {MAX_TOML_BYTES} bytes, the largest {what} read (MAX_TOML_BYTES)"
    if info.st_size > MAX_TOML_BYTES:
        raise InputError(path, None, too_big)
    try:
        with path.open("rb") as f:
            data = f.read(MAX_TOML_BYTES + 1)
    except OSError as exc:
        raise InputError(path, None, f"cannot read {what}: {exc.__class__.__name__}") from None
    if len(data) > MAX_TOML_BYTES:  # it grew after the stat
        raise InputError(path, None, too_big)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise InputError(path, None, f"cannot read {what}: not UTF-8 text") from None
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(path, None, f"malformed TOML: {exc}") from None
    except RecursionError:
        raise InputError(
            path, None, f"tables and arrays nest deeper than {MAX_TOML_DEPTH} levels"
        ) from None
    check_depth(doc, path)
    return doc


def dotted(loc: tuple[Any, ...]) -> str:
    """`('commands', 2, 'depth_m')` -> `commands[2].depth_m`."""
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out


def _describe(value: Any) -> str:
    if isinstance(value, float) and not math.isfinite(value):
        return repr(value)
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def input_error_from(
    exc: ValidationError, path: str | Path, *, prefix: tuple[Any, ...] = ()
) -> InputError:
    """The first pydantic error as an `InputError` naming the file and the dotted key."""
    err = exc.errors(include_url=False)[0]
    loc = tuple(prefix) + tuple(err.get("loc", ()))
    kind = err.get("type", "")
    msg = err.get("msg", "invalid value")
    if kind == "extra_forbidden":
        msg = "unknown key"
    elif kind == "missing":
        msg = "missing key"
    elif kind == "finite_number":
        msg = f"must be a finite number, got {_describe(err.get('input'))}"
    elif "input" in err and not isinstance(err["input"], dict) and kind != "model_type":
        msg = f"{msg}, got {_describe(err.get('input'))}"
    # pydantic's model-validator errors carry a "Value error, " prefix that says nothing.
    msg = msg.removeprefix("Value error, ").removeprefix("Assertion failed, ")
    return InputError(path, dotted(loc) or None, msg)


_ENTRY_KEYS = frozenset({"value", "unit", "source"})


def unwrap_section(
    section: Any, path: str | Path, where: str, provenance: dict[str, str]
) -> dict[str, Any]:
    """`{key: {value, unit, source}}` -> `{key: value}`, recording each source under
    `where.key` in `provenance`. A malformed entry is an `InputError` naming its key."""
    if not isinstance(section, dict):
        raise InputError(path, where, "expected a table")
    out = {}
    for key, entry in section.items():
        full = f"{where}.{key}"
        if not isinstance(entry, dict) or not set(entry) <= _ENTRY_KEYS:
            raise InputError(path, full, "expected a table { value, unit, source }")
        missing = _ENTRY_KEYS - set(entry)
        if missing:
            raise InputError(path, f"{full}.{sorted(missing)[0]}", "missing key")
        if not isinstance(entry["source"], str) or not entry["source"].strip():
            raise InputError(path, f"{full}.source", "must be a non-empty string")
        out[key] = entry["value"]
        provenance[full] = entry["source"]
    return out


_OVERRIDE = "override: "


# Loaded data files, by everything a load depends on (the file's content and the request):
# a batch of a thousand vehicles reads its coefficient, weights and sensors files once, not a
# thousand times. The models are frozen; each caller gets its own copy of the provenance.
_LOADED: dict[tuple, tuple[BaseModel, dict[str, str]]] = {}
_MAX_LOADED = 4096


def load_entries_file(
    path: str | Path,
    model: type[M],
    *,
    what: str,
    overrides: Mapping[str, Any] | None = None,
    overrides_source: str | Path | None = None,
    overrides_prefix: str,
    plain_keys: tuple[str, ...] = ("schema",),
    named_tables: tuple[str, ...] = (),
    named_by: tuple[str | Path, str] | None = None,
) -> tuple[M, dict[str, str]]:
    """Load a data file of `{value, unit, source}` entries into `model`, keeping provenance.

    `plain_keys` are top-level values without provenance (`schema` becomes the field
    `schema_`); `named_tables` hold named sub-tables of entries (`initial_states.table1`).
    `overrides` is `{section: {key: value}}` from a scenario; a key the file lacks, and any
    invalid value it brings, is an `InputError` naming `overrides_source` and
    `overrides_prefix.section.key`. `named_by` is the (file, key) that named `path` (a
    scenario's `controller.gains`): a `path` that is missing or not a regular file is an
    `InputError` naming them and then `path`, since the fix is there. Every other error names
    `path` and the file's key. Loads are memoised by the file's path and content (a digest)
    and the request."""
    path = Path(path)
    if named_by is not None:
        try:
            regular_file(path, what=what)
        except InputError as exc:
            raise InputError(named_by[0], named_by[1], str(exc)) from None
    key = _load_key(
        path,
        model,
        what,
        overrides,
        overrides_source,
        overrides_prefix,
        (plain_keys, named_tables),
    )
    if key is not None and key in _LOADED:
        loaded, provenance = _LOADED[key]
        return loaded, dict(provenance)  # type: ignore[return-value]
    result = _load_entries_file(
        path,
        model,
        what=what,
        overrides=overrides,
        overrides_source=overrides_source,
        overrides_prefix=overrides_prefix,
        plain_keys=plain_keys,
        named_tables=named_tables,
    )
    if key is not None:
        if len(_LOADED) >= _MAX_LOADED:
            _LOADED.clear()
        _LOADED[key] = (result[0], dict(result[1]))
    return result


# What is derived from loaded models (a physical check, a derived coefficient, a design's
# key), by the identity of those models: the memo above gives a batch's vehicles one model
# object per file and request, so what is derived from it is worked out once, not once per
# vehicle. The models are frozen; the entries hold them, so an id is not reused meanwhile.
_DERIVED: dict[tuple, tuple[tuple[object, ...], Any]] = {}


def derived(inputs: tuple[object, ...], extra: Hashable, compute: Callable[[], R]) -> R:
    """`compute()`, remembered for these very objects `inputs` (by identity) and the hashable
    `extra`: the same objects and `extra` give the first result again. A `compute` that
    raises is not remembered."""
    key = (tuple(id(x) for x in inputs), extra)
    hit = _DERIVED.get(key)
    if hit is not None and all(a is b for a, b in zip(hit[0], inputs, strict=True)):
        return hit[1]
    value = compute()
    if len(_DERIVED) >= _MAX_LOADED:
        _DERIVED.clear()
    _DERIVED[key] = (inputs, value)
    return value


# Each file's content digest by its identity on disk and its times and size: a file
# rewritten gets a new change time (and, through the digest, a new load) while a batch's
# thousand reads of an unchanged file hash it once. A file changed less than _RACY_NS ago
# is hashed at every read (git's "racy" rule): where the kernel's clock ticks coarsely, two
# writes of the same size within one tick would share their times.
_DIGESTS: dict[tuple, str] = {}
_RACY_NS = 2_000_000_000


def _digest(path: Path, st: os.stat_result) -> str:
    signature = (str(path), st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns, st.st_ctime_ns)
    digest = _DIGESTS.get(signature)
    if digest is None:
        digest = hashlib.sha256(path.read_bytes()).hexdigest()
        if time.time_ns() - max(st.st_mtime_ns, st.st_ctime_ns) >= _RACY_NS:
            if len(_DIGESTS) >= _MAX_LOADED:
                _DIGESTS.clear()
            _DIGESTS[signature] = digest
    return digest


_PARSED: dict[tuple, dict[str, Any]] = {}


def read_toml_memo(path: str | Path, *, what: str = "file") -> dict[str, Any]:
    """`read_toml(path)`, parsed once per content of the file (its digest: a rewritten file is
    read again): a copy of the parse each call, for the files every run of a sweep's plan
    reads (the basin). What `read_toml` refuses it refuses alike, each time."""
    path = Path(path)
    try:
        st = path.stat()
        key = (_digest(path, st), str(path), what) if _memoisable(st) else None
    except OSError:
        key = None
    if key is None:
        return read_toml(path, what=what)
    parsed = _PARSED.get(key)
    if parsed is None:
        parsed = read_toml(path, what=what)
        if len(_PARSED) >= _MAX_LOADED:
            _PARSED.clear()
        _PARSED[key] = parsed
    return copy.deepcopy(parsed)


def _memoisable(st: os.stat_result) -> bool:
    return stat.S_ISREG(st.st_mode) and st.st_size <= MAX_TOML_BYTES


def _load_key(
    path: Path,
    model: type[BaseModel],
    what: str,
    overrides: Mapping[str, Any] | None,
    overrides_source: str | Path | None,
    prefix: str,
    tables: tuple[tuple[str, ...], tuple[str, ...]],
) -> tuple | None:
    """The memo key of a load: the file's content (a digest: a rewritten file is a new load)
    and the request; None when it cannot be formed (an unreadable or oversized file,
    overrides that are not plain TOML data), and then the load runs and says what is wrong."""
    try:
        st = path.stat()
        if not _memoisable(st):
            return None
        digest = _digest(path, st)
        request = json.dumps(overrides or {}, sort_keys=True, allow_nan=True)
    except (OSError, TypeError, ValueError, RuntimeError):
        return None
    # The overrides' source only names them in errors: without overrides it changes nothing.
    source = str(overrides_source) if overrides else None
    return (digest, str(path), model, what, request, source, prefix, tables)


def _load_entries_file(
    path: Path,
    model: type[M],
    *,
    what: str,
    overrides: Mapping[str, Any] | None,
    overrides_source: str | Path | None,
    overrides_prefix: str,
    plain_keys: tuple[str, ...],
    named_tables: tuple[str, ...],
) -> tuple[M, dict[str, str]]:
    raw = read_toml(path, what=what)
    values: dict[str, Any] = {}
    provenance: dict[str, str] = {}
    for key, section in raw.items():
        if key in plain_keys:
            values["schema_" if key == "schema" else key] = section
        elif key in named_tables:
            if not isinstance(section, dict):
                raise InputError(path, key, "expected a table of named tables")
            values[key] = {
                name: unwrap_section(sub, path, f"{key}.{name}", provenance)
                for name, sub in section.items()
            }
        else:
            values[key] = unwrap_section(section, path, key, provenance)
    source = Path(overrides_source) if overrides_source else path
    file_values = {k: dict(v) if isinstance(v, dict) else v for k, v in values.items()}
    for section, entries in (overrides or {}).items():
        key = f"{overrides_prefix}.{section}"
        if section in plain_keys or section in named_tables or section not in values:
            raise InputError(source, key, "unknown key")
        if not isinstance(entries, Mapping):
            raise InputError(source, key, "expected a table of values")
        for name, value in entries.items():
            if name not in values[section]:
                raise InputError(source, f"{key}.{name}", "unknown key")
            values[section][name] = value
            provenance[f"{section}.{name}"] = f"{_OVERRIDE}{source}"
    try:
        return model.model_validate(values), provenance
    except ValidationError as exc:
        error = _file_error(model, file_values, path)
        if error is None:  # the file alone is valid: the overrides are at fault
            raise input_error_from(exc, source, prefix=(overrides_prefix,)) from None
        raise error from None


def _file_error(model: type[BaseModel], values: dict[str, Any], path: Path) -> InputError | None:
    """The file's own first validation error (without any overrides), or None if it is valid."""
    try:
        model.model_validate(values)
    except ValidationError as exc:
        error = input_error_from(exc, path)
        if error.key and error.key.startswith("schema_"):
            error = InputError(path, "schema", "unknown schema; " + error.detail)
        return error
    return None
