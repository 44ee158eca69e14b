"""The sweep file's schema (sim/study/sweep/spec.py): bad sampling names its key."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

from sim.cli import main
from sim.errors import InputError
from sim.study.sweep.spec import load_sweep, parse_sweep
from tests.conftest import SWEEP_MC
from tests.study.sweep.conftest import sampling, write


@pytest.mark.parametrize(
    ("method", "n", "key", "needle"),
    [
        ("random", 0, "sampling.n", "greater than or equal to 1"),
        ("lhs", None, "sampling", "needs 'n'"),
        ("grid", 4, "sampling", "remove 'n'"),
        ("sobol", 12, "sampling", "powers of two"),
    ],
)
def test_bad_sampling_exits_2_naming_the_key(sweep_dir, capsys, method, n, key, needle):
    path = write(sweep_dir, "bad.toml", sampling(method, n, "[initial.psi_deg]\nvalues = [1.0]"))
    assert main(["sweep", str(path), "--out", str(sweep_dir / "bad_out")]) == 2
    err = capsys.readouterr().err
    assert f"bad.toml: {key}" in err and needle in err, err


def test_a_sweep_file_parses_with_its_name_and_defaults(sweep_dir):
    spec = load_sweep(sweep_dir / "mc.toml")
    assert spec.name == "mc" and spec.base == "short.toml"
    assert spec.sampling.method == "lhs" and spec.sampling.n == 4 and spec.sampling.seed == 3
    assert spec.controller_model == "nominal" and spec.sampling.run_seed == "base"
    assert spec.resolve("short.toml") == sweep_dir / "short.toml"
    assert spec.resolve("/abs/base.toml") == Path("/abs/base.toml")
    assert spec.pmm.dist == "uniform" and spec.pmm.spread == 0.1
    assert spec.initial.psi_deg.mode == "absolute"
    # Without a name the file's stem is the name.
    unnamed = parse_sweep(
        {k: v for k, v in tomllib.loads(SWEEP_MC).items() if k != "name"}, sweep_dir / "x2.toml"
    )
    assert unnamed.name == "x2"


@pytest.mark.parametrize(
    ("axis", "needle"),
    [
        (
            {"dist": "uniform", "spread": 1.0, "low": 0.0, "mode": "absolute"},
            "'spread' or 'low' and 'high', not both",
        ),
        ({"dist": "normal", "mode": "absolute"}, "dist 'normal' needs 'sd'"),
        (
            {"dist": "normal", "sd": 1.0, "low": 0.0, "mode": "absolute"},
            "dist 'normal' takes no 'low'",
        ),
        ({"dist": "loguniform", "low": 0.0, "high": 1.0, "mode": "scale"}, "needs low > 0"),
        (
            {"dist": "uniform", "low": 2.0, "high": 1.0, "mode": "absolute"},
            "empty axis: low (2.0) must be below high (1.0)",
        ),
        ({"values": [1.0, True]}, "all booleans, all numbers or all strings"),
        ({"values": [1.0, 2.0], "mode": "relative"}, "mode must be 'set'"),
        ({"values": [1.0], "levels": 2}, "takes no low, high, spread, sd or levels"),
        ({"dist": "uniform", "values": [1.0], "mode": "set"}, "dist 'uniform' takes no 'values'"),
    ],
)
def test_an_axis_that_is_not_one_names_its_key(sweep_dir, axis, needle):
    data = tomllib.loads(SWEEP_MC)
    data["initial"]["psi_deg"] = axis
    with pytest.raises(InputError) as info:
        parse_sweep(data, sweep_dir / "bad.toml")
    assert info.value.key == "initial.psi_deg" and needle in info.value.detail, info.value


@pytest.mark.parametrize(
    ("change", "key", "needle"),
    [
        ({"schema": "auvsim.sweep/2"}, "schema", "auvsim.sweep/1"),
        ({"name": "has space"}, "name", "pattern"),
        ({"base": "base.json"}, "base", "pattern"),
        ({"path": "x"}, "path", "unknown key"),
        ({"pmm": {"values": [1.0]}}, "pmm", "one spread for many coefficients"),
        (
            {"surface": {"buoyancy": {"dist": "uniform", "spread": 1.0, "mode": "set"}}},
            "surface",
            "is a switch",
        ),
        ({"sampling": {"method": "lhs", "n": 2_000_000}}, "sampling.n", "1000000"),
    ],
)
def test_a_bad_sweep_table_names_its_key(sweep_dir, change, key, needle):
    data = {**tomllib.loads(SWEEP_MC), **change}
    with pytest.raises(InputError) as info:
        parse_sweep(data, sweep_dir / "bad.toml")
    assert info.value.key == key and needle in info.value.detail, info.value
    with pytest.raises(InputError, match="a sweep must be a TOML table"):
        parse_sweep([1, 2], sweep_dir / "bad.toml")
