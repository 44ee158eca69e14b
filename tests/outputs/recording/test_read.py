"""Reading a recording back (sim/outputs/recording/read.py): `check_rrd` refuses what is not
one, `read_recording` gives every entity's rows in time order."""

from __future__ import annotations

import numpy as np
import pytest

from sim.errors import InputError
from sim.outputs.recording import (
    check_rrd,
    is_recording_file,
    read_recording,
    record_run,
    recording_ids,
)
from sim.run.runner import run_scenario
from tests.conftest import SCENARIOS, scenario_with


def test_check_rrd_rejects_what_is_not_a_recording(tmp_path):
    with pytest.raises(InputError, match="recording not found"):
        check_rrd(tmp_path / "none.rrd")
    (tmp_path / "x.txt").write_text("hello")
    with pytest.raises(InputError, match=r"x.txt: not an \.rrd file"):
        check_rrd(tmp_path / "x.txt")
    (tmp_path / "bad.rrd").write_bytes(b"not a recording at all")
    with pytest.raises(InputError, match=r"bad\.rrd: not a Rerun recording"):
        check_rrd(tmp_path / "bad.rrd")
    with pytest.raises(InputError, match="is a directory"):
        check_rrd(tmp_path)


@pytest.fixture(scope="module")
def cruise(tmp_path_factory):
    result = run_scenario(
        scenario_with(SCENARIOS / "open_loop_cruise.toml", run={"duration_s": 3.0})
    )
    path = record_run(result, tmp_path_factory.mktemp("rec") / "cruise.rrd")
    return result, path


def test_a_recording_reads_back_in_time_order_with_its_ids(cruise):
    result, path = cruise
    rec = read_recording(path)
    assert (rec.application_id, rec.recording_id) == recording_ids(result)
    assert list(rec.entities) == sorted(rec.entities)
    for name, entity in rec.entities.items():
        if entity.times is not None:
            assert np.all(np.diff(entity.times) >= 0), name
            assert all(len(rows) == entity.times.size for rows in entity.columns.values()), name
    depth = rec["/series/depth/z"]
    np.testing.assert_allclose(depth.times, result.column("t"), atol=1e-9)
    np.testing.assert_allclose(depth.scalars(), -result.column("z"), rtol=1e-12)
    assert depth.rows("Scalars:scalars")[0] == [depth.scalars()[0]]
    assert rec.blueprint_ids  # the default blueprint travels with it
    with pytest.raises(KeyError):
        rec["/no/such/entity"]


def test_what_starts_like_a_recording(cruise, tmp_path):
    _, path = cruise
    assert is_recording_file(path)
    (tmp_path / "text.rrd").write_text("hello")
    assert not is_recording_file(tmp_path / "text.rrd")
    assert not is_recording_file(tmp_path / "missing.rrd")
    assert check_rrd(path) == path
