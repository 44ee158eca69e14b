"""The design cache's files are private and only the user's own are trusted
(controllers/design_cache.py): folders 0700 and entries 0600 whatever the umask; an entry or
a folder another user owns is not read (a miss, designed again) and not written into."""

from __future__ import annotations

import os
import stat

import pytest

from controllers.design_cache import controller_with_provenance, design_key
from tests.controllers.conftest import forget

POSIX = pytest.mark.skipif(not hasattr(os, "getuid"), reason="POSIX owners and modes")
# An owner that is not the user running the tests (chown needs root).
OTHER_UID = 54321


@POSIX
def test_folders_are_0700_and_entries_0600_under_a_permissive_umask(fresh, config, vehicle):
    old = os.umask(0)
    try:
        _, prov = controller_with_provenance(config, vehicle.params)
    finally:
        os.umask(old)
    assert prov.source == "computed"
    entry = fresh / "lq" / f"{design_key(config, vehicle.params)}.npz"
    assert stat.S_IMODE(entry.stat().st_mode) == 0o600
    for folder in (fresh, fresh / "lq"):
        assert stat.S_IMODE(folder.stat().st_mode) == 0o700, folder
    # Nothing else was left beside the entry (no temporary of the write).
    assert [p.name for p in (fresh / "lq").iterdir()] == [entry.name]


@POSIX
@pytest.mark.skipif(os.geteuid() != 0, reason="giving a file to another user needs root")
@pytest.mark.parametrize("what", ["entry", "kind folder", "cache folder"])
def test_what_another_user_owns_is_not_trusted(fresh, config, vehicle, monkeypatch, what):
    controller_with_provenance(config, vehicle.params)
    entry = fresh / "lq" / f"{design_key(config, vehicle.params)}.npz"
    target = {"entry": entry, "kind folder": fresh / "lq", "cache folder": fresh}[what]
    os.chown(target, OTHER_UID, -1)
    before = entry.read_bytes()
    forget(monkeypatch)
    _, prov = controller_with_provenance(config, vehicle.params)
    assert prov.source == "computed"  # not read
    if what == "entry":
        # In the user's own folder the foreign entry is replaced by the user's own design.
        assert entry.stat().st_uid == os.getuid() and entry.read_bytes() == before
        forget(monkeypatch)
        assert controller_with_provenance(config, vehicle.params)[1].source == "cached"
    else:
        # A folder of another user's is neither read nor written into: the entry as it was.
        assert [p.name for p in (fresh / "lq").iterdir()] == [entry.name]
        assert entry.read_bytes() == before
        forget(monkeypatch)
        assert controller_with_provenance(config, vehicle.params)[1].source == "computed"
