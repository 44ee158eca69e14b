"""Reading a Rerun recording back: `read_recording(path)` gives every entity's rows as numpy
arrays (the tests and the comparison of two recordings use it), `check_rrd(path)` checks that a
file is a readable recording, `is_recording_file(path)` that a file starts like one.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sim.errors import InputError, one_line
from sim.outputs.recording.layout import TIMELINE


def is_recording_file(path: Path) -> bool:
    """A file that starts like a Rerun recording (its magic bytes, RRF...): a previous
    recording, which a new one may replace."""
    try:
        with Path(path).open("rb") as f:
            return f.read(3) == b"RRF"
    except OSError:
        return False


@dataclass
class EntityData:
    """One entity's logged data: `times` (s, on sim_time; None if static) and per-component
    rows (`columns["Scalars:scalars"][k]` is row k's list of values)."""

    times: np.ndarray | None = None
    columns: dict[str, list] = field(default_factory=dict)
    static: dict[str, list] = field(default_factory=dict)

    def scalars(self) -> np.ndarray:
        """A Scalars series as a flat array (one value per row)."""
        return np.array([row[0] for row in self.columns["Scalars:scalars"]], dtype=float)

    def rows(self, component: str) -> list:
        return self.columns[component]


@dataclass
class Recording:
    """An `.rrd` file's recording store, and which stores the file holds."""

    application_id: str
    recording_id: str
    blueprint_ids: list[str]
    entities: dict[str, EntityData]

    def __getitem__(self, entity: str) -> EntityData:
        return self.entities[entity]


def check_rrd(path: str | Path) -> Path:
    """`path` if it is a readable `.rrd` with a recording in it, else `InputError`."""
    # rerun takes a while to import; only the functions that record or read need it.
    from rerun.chunk import RrdReader

    path = Path(path)
    if not path.exists():
        raise InputError(path, None, "recording not found")
    if path.is_dir():
        raise InputError(path, None, "is a directory, not an .rrd file")
    if path.suffix != ".rrd":
        raise InputError(path, None, "not an .rrd file (the viewer tells files by extension)")
    try:
        recordings = RrdReader(path).recordings()
    except Exception as exc:  # rerun raises ValueError/OSError with its decoder's message
        raise InputError(path, None, f"not a Rerun recording: {one_line(exc)}") from None
    if not recordings:
        raise InputError(path, None, "holds no recording")
    return path


def read_recording(path: str | Path) -> Recording:
    """Read an `.rrd`'s first recording: every entity's rows, sorted by sim_time."""
    # rerun takes a while to import; only the functions that record or read need it.
    from rerun.chunk import RrdReader

    path = check_rrd(path)
    reader = RrdReader(path)
    store = reader.recordings()[0]
    parts: dict[str, list[tuple[np.ndarray | None, dict[str, list]]]] = {}
    for chunk in reader.stream(store=store):
        batch = chunk.to_record_batch()
        cols = {}
        times = None
        for f, col in zip(batch.schema, batch.columns, strict=True):
            kind = (f.metadata or {}).get(b"rerun:kind", b"").decode()
            if f.name == TIMELINE:
                times = col.cast("int64").to_numpy() / 1e9
            elif kind == "data":
                cols[f.name] = col.to_pylist()
        parts.setdefault(chunk.entity_path, []).append((None if chunk.is_static else times, cols))
    entities = {}
    for entity, chunks in parts.items():
        data = EntityData()
        temporal = [(ts, c) for ts, c in chunks if ts is not None]
        for ts, c in chunks:
            if ts is None:
                data.static.update(c)
        if temporal:
            t_all = np.concatenate([ts for ts, _ in temporal])
            order = np.argsort(t_all, kind="stable")
            data.times = t_all[order]
            names = sorted({k for _, c in temporal for k in c})
            for name in names:
                rows: list = []
                for ts, c in temporal:
                    rows.extend(c.get(name, [None] * len(ts)))
                data.columns[name] = [rows[k] for k in order]
        entities[entity] = data
    return Recording(
        application_id=store.application_id,
        recording_id=store.recording_id,
        blueprint_ids=[b.recording_id for b in reader.blueprints()],
        entities=dict(sorted(entities.items())),
    )
