"""Designs computed once (controllers/design_cache.py): the key is the inputs and the code;
the same key gives the same arrays, from memory or from the disk, bit for bit; the disk is not
trusted (a corrupt, foreign or tampered entry is a miss, a folder others may write is not
used); AUVSIM_CACHE_DIR="" switches the disk cache off; the LQG's filters and the
reconfigurable LQ's tables are cached as the gain table is."""

from __future__ import annotations

import os
import shutil
import stat

import numpy as np
import pytest

import controllers.design_cache as design_cache
from controllers.config import build_controller
from controllers.design_cache import (
    CACHE_ENV,
    arrays_digest,
    cached_controller,
    cached_designs,
    cached_kalman,
    cached_reconfigurable,
    controller_with_provenance,
    design_cache_dir,
    design_key,
)
from controllers.estimator import design_kalman
from controllers.reconfigure import build_reconfigurable, healthy, with_lost
from tests.controllers.conftest import forget

FIELDS = ("speeds", "Kx", "Ki", "dt", "u0", "n0", "u_low", "n_min", "n_max")


def _same(a, b, fields=FIELDS) -> None:
    for name in fields:
        x, y = np.asarray(getattr(a, name)), np.asarray(getattr(b, name))
        same = np.array_equal(x, y, equal_nan=x.dtype.kind == "f")
        assert x.dtype == y.dtype and x.shape == y.shape and same, name


def test_the_key_is_the_weights_and_the_vehicle(config, vehicle):
    key = design_key(config, vehicle.params)
    assert len(key) == 32 and key == design_key(config, vehicle.params)
    heavier_q = config.model_copy(update={"Q": config.Q.model_copy(update={"psi": 3001.0})})
    assert design_key(heavier_q, vehicle.params) != key
    slower_yaw = vehicle.params.replace("damping", N_r=-0.024)
    assert design_key(config, slower_yaw) != key
    assert design_cache.inputs_key("kalman", [1]) != design_cache.inputs_key("lq", [1])


def test_the_same_key_gives_the_same_design_computed_once(fresh, config, vehicle, monkeypatch):
    a, first = controller_with_provenance(config, vehicle.params)
    assert (first.kind, first.source) == ("lq", "computed")
    assert first.key == design_key(config, vehicle.params)
    _same(a, build_controller(config, vehicle.params)[0])
    monkeypatch.setattr(design_cache, "build_controller", lambda *a: pytest.fail("designed"))
    b, second = controller_with_provenance(config, vehicle.params)
    assert second.source == "cached" and second.digest == first.digest
    _same(a, b)
    # summary.json's form is the same whether computed or cached.
    assert first.as_json() == second.as_json() == {"kind": "lq", "sha256": first.digest}
    assert first.digest == arrays_digest(design_cache.controller_arrays(a))


def test_the_disk_cache_round_trip_is_bit_identical(fresh, config, vehicle, monkeypatch):
    first = cached_controller(config, vehicle.params)
    entry = fresh / "lq" / f"{design_key(config, vehicle.params)}.npz"
    assert [p.name for p in entry.parent.iterdir()] == [entry.name]  # no temporary left
    assert stat.S_IMODE(entry.stat().st_mode) == 0o600
    assert stat.S_IMODE(entry.parent.stat().st_mode) == 0o700
    forget(monkeypatch)
    monkeypatch.setattr(design_cache, "build_controller", lambda *a: pytest.fail("designed"))
    second, prov = controller_with_provenance(config, vehicle.params)
    assert prov.source == "cached"
    _same(second, first)


@pytest.mark.parametrize("damage", ["garbage", "another_key", "tampered"])
def test_a_damaged_entry_is_a_miss_designed_again_and_replaced(
    fresh, config, vehicle, monkeypatch, damage
):
    params = vehicle.params
    good = cached_controller(config, params)
    entry = fresh / "lq" / f"{design_key(config, params)}.npz"
    if damage == "garbage":
        entry.write_bytes(b"not an npz file")
    elif damage == "another_key":
        # A whole entry, but another design's: stored under this design's name.
        other = config.model_copy(update={"R": config.R.model_copy(update={"uT": 2.0})})
        cached_controller(other, params)
        shutil.copy(fresh / "lq" / f"{design_key(other, params)}.npz", entry)
    else:
        # The gains changed, the entry's digest not: it no longer matches its arrays.
        with np.load(entry) as f:
            stored = {k: f[k] for k in f.files}
        stored["Kx"] = stored["Kx"] * 1.01
        with entry.open("wb") as out:
            np.savez(out, **stored)
    forget(monkeypatch)
    again, prov = controller_with_provenance(config, params)
    assert prov.source == "computed"
    _same(again, good)
    forget(monkeypatch)
    monkeypatch.setattr(design_cache, "build_controller", lambda *a: pytest.fail("designed"))
    assert controller_with_provenance(config, params)[1].source == "cached"  # rewritten


@pytest.mark.skipif(not hasattr(os, "getuid"), reason="POSIX owners and modes")
def test_a_folder_that_others_may_write_is_not_used(fresh, config, vehicle, monkeypatch):
    fresh.mkdir(mode=0o700)
    fresh.chmod(0o777)
    _, prov = controller_with_provenance(config, vehicle.params)
    assert prov.source == "computed" and list(fresh.iterdir()) == []
    forget(monkeypatch)
    assert controller_with_provenance(config, vehicle.params)[1].source == "computed"


@pytest.mark.skipif(not hasattr(os, "getuid"), reason="POSIX owners and modes")
@pytest.mark.parametrize("what", ["entry", "kind folder", "cache folder"])
@pytest.mark.parametrize("bit", [stat.S_IWGRP, stat.S_IWOTH], ids=["group", "others"])
def test_what_the_group_or_others_may_write_is_not_trusted(
    fresh, config, vehicle, monkeypatch, what, bit
):
    """Writable by more than its owner (the group alone is enough) and it is not read: the
    design is computed again. A writable entry in the user's own folders is replaced by the
    user's own, 0600; a writable folder is neither read nor written into."""
    params = vehicle.params
    good, _ = controller_with_provenance(config, params)
    entry = fresh / "lq" / f"{design_key(config, params)}.npz"
    target = {"entry": entry, "kind folder": fresh / "lq", "cache folder": fresh}[what]
    target.chmod(stat.S_IMODE(target.stat().st_mode) | bit)
    before = entry.read_bytes()
    forget(monkeypatch)
    again, prov = controller_with_provenance(config, params)
    assert prov.source == "computed"  # not read
    _same(again, good)
    forget(monkeypatch)
    source = controller_with_provenance(config, params)[1].source
    if what == "entry":
        assert stat.S_IMODE(entry.stat().st_mode) == 0o600 and source == "cached"
    else:
        assert stat.S_IMODE(target.stat().st_mode) == 0o700 | bit and source == "computed"
        assert [p.name for p in (fresh / "lq").iterdir()] == [entry.name]
        assert entry.read_bytes() == before


def test_an_empty_cache_dir_switches_the_disk_cache_off(monkeypatch, tmp_path, config, vehicle):
    monkeypatch.setattr(design_cache, "_MEMORY", {})
    monkeypatch.setenv(CACHE_ENV, "")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert design_cache_dir() is None
    _, prov = controller_with_provenance(config, vehicle.params)
    assert prov.source == "computed"
    assert list(tmp_path.iterdir()) == []  # nothing written anywhere


def test_where_the_cache_is(monkeypatch, tmp_path):
    monkeypatch.setenv(CACHE_ENV, str(tmp_path / "mine"))
    assert design_cache_dir() == tmp_path / "mine"
    monkeypatch.delenv(CACHE_ENV)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert design_cache_dir() == tmp_path / "xdg" / "auvsim"
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert design_cache_dir() == tmp_path / "home" / ".cache" / "auvsim"


def test_the_designs_of_the_gain_table_are_the_controllers(fresh, config, vehicle):
    key, designs = cached_designs(config, vehicle.params)
    assert key == design_key(config, vehicle.params)
    assert cached_designs(config, vehicle.params)[1] is designs
    ctrl = cached_controller(config, vehicle.params)
    assert len(designs) == ctrl.speeds.size
    for i, d in enumerate(designs):
        np.testing.assert_array_equal(d.Kx, ctrl.Kx[i])
        np.testing.assert_array_equal(d.Ki, ctrl.Ki[i])


def test_the_kalman_filter_is_cached_bit_for_bit(fresh, config, vehicle, monkeypatch):
    process = config.kalman.vector
    measurement = np.array([0.008, 1e-4, 1e-4, 0.005, 0.004, 0.003])
    f, prov = cached_kalman(
        config, vehicle.params, process_std=process, measurement_std=measurement
    )
    assert (prov.kind, prov.source) == ("kalman", "computed")
    direct = design_kalman(
        cached_designs(config, vehicle.params)[1], process_std=process, measurement_std=measurement
    )
    fields = ("speeds", "Phi", "Gamma", "Qd", "R", "P_ss", "L_ss", "process_std", "dt")
    _same(f, direct, fields)
    # Other noise, another filter.
    other = cached_kalman(
        config, vehicle.params, process_std=process, measurement_std=2 * measurement
    )[1]
    assert other.key != prov.key and other.digest != prov.digest
    forget(monkeypatch)
    monkeypatch.setattr(design_cache, "design_kalman", lambda *a, **k: pytest.fail("designed"))
    g, again = cached_kalman(
        config, vehicle.params, process_std=process, measurement_std=measurement
    )
    assert again.source == "cached" and again.key == prov.key
    _same(g, f, fields)


def test_the_reconfigurable_table_is_cached_bit_for_bit(fresh, config, vehicle, monkeypatch):
    t = vehicle.params.thrust
    healths = (healthy(n_min=t.n_min, n_max=t.n_max), with_lost(2, n_min=t.n_min, n_max=t.n_max))
    table, prov = cached_reconfigurable(config, vehicle.params, healths)
    assert (prov.kind, prov.source) == ("reconfigured", "computed")
    direct, _ = build_reconfigurable(config, vehicle.params, healths)
    fields = ("Kx", "Ki", "pinned", "pinned_rps", "n_lo", "n_hi", "offset_decay")
    _same(table, direct, fields)
    _same(table.base, direct.base)
    forget(monkeypatch)
    monkeypatch.setattr(design_cache, "build_reconfigurable", lambda *a: pytest.fail("designed"))
    again, prov2 = cached_reconfigurable(config, vehicle.params, healths)
    assert prov2.source == "cached"
    _same(again, direct, fields)
    for h, d in zip(again.healths, direct.healths, strict=True):
        np.testing.assert_array_equal(h.pinned, d.pinned)
        np.testing.assert_array_equal(h.scale, d.scale)
