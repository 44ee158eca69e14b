"""Reading TOML data files (sim/tomlfile.py): what `read_toml` refuses in bounded work (not a
regular file, too large, not UTF-8, malformed, nested too deep), the strict value types,
validation errors as one-line `InputError`s naming the dotted key, `{value, unit, source}`
entries with their provenance, and memoised loads that follow the file's content."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Annotated

import pytest
from pydantic import BaseModel, ConfigDict, ValidationError

import sim.tomlfile as tomlfile
from sim.cli import main
from sim.dynamics.params import VehicleParams
from sim.errors import InputError
from sim.tomlfile import (
    MAX_TOML_BYTES,
    MAX_TOML_DEPTH,
    Count,
    Flag,
    Number,
    Sign,
    check_depth,
    dotted,
    input_error_from,
    load_entries_file,
    nesting_depth,
    read_toml,
    unwrap_section,
    within,
)
from tests.conftest import VEHICLE_TOML


def run_cli(*args: str) -> int:
    return main(list(args))


@pytest.mark.parametrize(
    ("make", "needle"),
    [
        (
            lambda d: (os.mkfifo(d / "fifo.toml"), d / "fifo.toml")[1],
            "is not a regular file (a device, FIFO or socket)",
        ),
        (lambda d: Path("/dev/zero"), "is not a regular file (a device, FIFO or socket)"),
        (
            lambda d: ((d / "dir.toml").mkdir(), d / "dir.toml")[1],
            "is a directory, not a scenario file",
        ),
    ],
    ids=["fifo", "device", "directory"],
)
def test_a_scenario_that_is_not_a_regular_file_is_bad_input(tmp_path, capsys, make, needle):
    path = make(tmp_path)  # reading a FIFO would block, a device would never end
    assert run_cli("run", str(path), "--out", str(tmp_path / "out")) == 2
    assert capsys.readouterr().err.strip() == f"auvsim: error: {path}: {needle}"
    assert not (tmp_path / "out").exists()


def test_read_toml_refuses_what_it_cannot_read_naming_the_file(tmp_path):
    with pytest.raises(InputError, match=r"gone\.toml: scenario not found$") as info:
        read_toml(tmp_path / "gone.toml", what="scenario")
    assert info.value.file == str(tmp_path / "gone.toml") and info.value.key is None
    big = tmp_path / "big.toml"
    big.write_bytes(b"# " + b"x" * MAX_TOML_BYTES + b"\n")
    with pytest.raises(InputError, match=f"is over {MAX_TOML_BYTES} bytes, the largest file read"):
        read_toml(big)
    latin = tmp_path / "latin.toml"
    latin.write_bytes('name = "caf\xe9"\n'.encode("latin-1"))
    with pytest.raises(InputError, match="cannot read file: not UTF-8 text"):
        read_toml(latin)
    bad = tmp_path / "bad.toml"
    bad.write_text("a = \n")
    with pytest.raises(InputError, match=r"bad\.toml: malformed TOML: "):
        read_toml(bad)


def test_nesting_is_counted_and_refused_beyond_the_limit(tmp_path):
    assert nesting_depth(3) == 0
    assert nesting_depth({"a": 1}) == 1
    assert nesting_depth({"a": {"b": [1, [2]]}}) == 4
    assert nesting_depth([[], [[[]]]]) == 4
    deep: object = 1
    for _ in range(MAX_TOML_DEPTH):
        deep = [deep]
    check_depth(deep, "ok.toml")  # exactly the limit: accepted
    with pytest.raises(
        InputError, match=f"deep.toml: tables and arrays nest deeper than {MAX_TOML_DEPTH}"
    ):
        check_depth([deep], "deep.toml")
    # Read from a file: the limit holds there too, and a file at the limit reads back whole.
    path = tmp_path / "at_limit.toml"
    path.write_text("a = " + "[" * (MAX_TOML_DEPTH - 1) + "]" * (MAX_TOML_DEPTH - 1) + "\n")
    assert nesting_depth(read_toml(path)) == MAX_TOML_DEPTH


def test_dotted_keys_index_lists_in_brackets():
    assert dotted(("commands", 2, "depth_m")) == "commands[2].depth_m"
    assert dotted((0, "a")) == "[0].a"
    assert dotted(("a", 1, 2)) == "a[1][2]"
    assert dotted(()) == ""


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")

    x: Number
    flag: Flag = False
    count: Count = 0
    sign: Sign = 1
    bounded: Annotated[Number, within(0.0, 2.5, "m (a test bound)")] = 1.0


@pytest.mark.parametrize(
    ("data", "key", "message"),
    [
        ({"x": True}, "x", "Input should be a valid number, got True"),
        ({"x": "1.0"}, "x", "Input should be a valid number, got '1.0'"),
        ({"x": float("nan")}, "x", "must be a finite number, got nan"),
        ({"x": 1.0, "flag": 1}, "flag", "Input should be a valid boolean, got 1"),
        ({"x": 1.0, "count": 2.0}, "count", "Input should be a valid integer, got 2.0"),
        ({"x": 1.0, "sign": 0}, "sign", "must be -1 or 1, got 0"),
        ({"x": 1.0, "sign": True}, "sign", "Input should be a valid integer, got True"),
        (
            {"x": 1.0, "bounded": 3.0},
            "bounded",
            "must be within [0, 2.5] m (a test bound), got 3.0",
        ),
        ({"x": 1.0, "colour": "red"}, "colour", "unknown key"),
        ({}, "x", "missing key"),
    ],
)
def test_strict_types_and_their_one_line_errors(data, key, message):
    with pytest.raises(ValidationError) as info:
        _Strict.model_validate(data)
    err = input_error_from(info.value, "f.toml", prefix=("table",))
    assert err.key == f"table.{key}"
    assert err.detail == message
    assert str(err) == f"f.toml: table.{key}: {message}"


def test_an_integer_is_a_number_and_keeps_its_value():
    assert _Strict.model_validate({"x": 3}).x == 3.0
    long = "x" * 100
    with pytest.raises(ValidationError) as info:
        _Strict.model_validate({"x": long})
    detail = input_error_from(info.value, "f.toml").detail
    assert detail.endswith("...") and len(detail) < 120  # a long value is cut short


def test_entries_keep_their_sources_and_name_a_malformed_one():
    provenance: dict[str, str] = {}
    values = unwrap_section(
        {"m": {"value": 1.0, "unit": "kg", "source": "Appendix B"}},
        "f.toml",
        "rigid_body",
        provenance,
    )
    assert values == {"m": 1.0} and provenance == {"rigid_body.m": "Appendix B"}
    cases = [
        ([1, 2], "rigid_body", "expected a table"),
        ({"m": 1.0}, "rigid_body.m", "expected a table { value, unit, source }"),
        ({"m": {"value": 1.0, "unit": "kg"}}, "rigid_body.m.source", "missing key"),
        ({"m": {"value": 1.0, "unit": "kg", "source": "  "}}, "rigid_body.m.source", "non-empty"),
        ({"m": {"value": 1.0, "unit": "kg", "source": "x", "note": "y"}}, "rigid_body.m", "table"),
    ]
    for section, key, needle in cases:
        with pytest.raises(InputError) as info:
            unwrap_section(section, "f.toml", "rigid_body", {})
        assert info.value.key == key and needle in info.value.detail, (section, info.value)


def test_loads_are_memoised_by_content_and_give_each_caller_its_own_provenance(tmp_path):
    path = tmp_path / "v.toml"
    path.write_text(VEHICLE_TOML.read_text())

    def load(**kw):
        return load_entries_file(
            path,
            VehicleParams,
            what="vehicle coefficient file",
            overrides_prefix="vehicle.overrides",
            plain_keys=("schema", "name"),
            named_tables=("initial_states",),
            **kw,
        )

    a, prov_a = load()
    b, prov_b = load()
    assert a is b  # the same frozen model: read once
    prov_a["rigid_body.m"] = "changed by a caller"
    assert prov_b["rigid_body.m"] == "Appendix B, m" == load()[1]["rigid_body.m"]
    # Overrides are part of the request: another value, another load.
    c, prov_c = load(overrides={"rigid_body": {"m": 700.0}}, overrides_source="s.toml")
    assert c.rigid_body.m == 700.0 and a.rigid_body.m == 652.8
    assert prov_c["rigid_body.m"] == "override: s.toml"
    # A rewritten file is a new load, whatever its path.
    path.write_text(VEHICLE_TOML.read_text().replace("value = 652.8", "value = 600.0"))
    assert load()[0].rigid_body.m == 600.0
    with pytest.raises(InputError, match=r"s\.toml: vehicle\.overrides\.wings: unknown key"):
        load(overrides={"wings": {"x": 1.0}}, overrides_source="s.toml")
    with pytest.raises(InputError, match=r"vehicle\.overrides\.rigid_body: expected a table"):
        load(overrides={"rigid_body": 3.0}, overrides_source="s.toml")


def test_a_file_rewritten_at_once_with_the_same_size_is_read_again(tmp_path):
    """The digest of an unchanged file is remembered by its times and size; a file rewritten
    within the kernel clock's tick, its size the same, shares its times: one changed less
    than two seconds ago is hashed at every read. An old file rewritten with its old
    modification time put back still has a new change time."""
    path = tmp_path / "v.toml"
    text = VEHICLE_TOML.read_text()
    same_size = text.replace("value = 652.8", "value = 600.8")
    assert len(same_size) == len(text)

    def mass() -> float:
        return load_entries_file(
            path,
            VehicleParams,
            what="vehicle coefficient file",
            overrides_prefix="vehicle.overrides",
            plain_keys=("schema", "name"),
            named_tables=("initial_states",),
        )[0].rigid_body.m

    for _ in range(3):  # fast rewrites, in place
        path.write_text(text)
        assert mass() == 652.8
        path.write_text(same_size)
        assert mass() == 600.8
    old = path.stat().st_mtime_ns - 10**10
    path.write_text(text)
    os.utime(path, ns=(old, old))
    assert mass() == 652.8
    path.write_text(same_size)
    os.utime(path, ns=(old, old))  # mtime as it was: the change time is not
    assert mass() == 600.8


def test_derived_values_are_remembered_for_the_same_objects_only():
    from sim.tomlfile import derived

    a, b = [1.0, 2.0], [1.0, 2.0]  # equal, not the same object
    calls = []

    def compute(x):
        calls.append(x)
        return sum(x)

    assert derived((a,), "sum", lambda: compute(a)) == 3.0
    assert derived((a,), "sum", lambda: compute(a)) == 3.0
    assert derived((b,), "sum", lambda: compute(b)) == 3.0
    assert derived((a,), "other", lambda: compute(a)) == 3.0
    assert calls == [a, b, a]

    def fail():
        calls.append("failed")
        raise ValueError("no")

    for _ in range(2):
        with pytest.raises(ValueError):
            derived((a,), "fails", fail)
    assert calls[-2:] == ["failed", "failed"]  # an error is not remembered


def test_read_toml_memo_parses_each_content_once_and_hands_out_copies(tmp_path, monkeypatch):
    path = tmp_path / "basin.toml"
    path.write_text("[basin]\nlength_m = 50.0\n", encoding="utf-8")
    parses = []
    real = tomlfile.tomllib.loads
    monkeypatch.setattr(tomlfile.tomllib, "loads", lambda text: parses.append(text) or real(text))
    first = tomlfile.read_toml_memo(path, what="basin file")
    first["basin"]["length_m"] = -1.0  # the caller's copy, not the memo's
    again = tomlfile.read_toml_memo(path, what="basin file")
    assert again == {"basin": {"length_m": 50.0}} and len(parses) == 1
    path.write_text("[basin]\nlength_m = 30.0\n", encoding="utf-8")  # a new content: read anew
    assert tomlfile.read_toml_memo(path, what="basin file") == {"basin": {"length_m": 30.0}}
    assert len(parses) == 2
    path.unlink()
    for _ in range(2):  # what read_toml refuses, it refuses each time
        with pytest.raises(InputError, match="basin file not found"):
            tomlfile.read_toml_memo(path, what="basin file")
