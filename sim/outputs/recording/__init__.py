"""A run as a Rerun recording (`.rrd`, rerun-sdk 0.41): its layout and blueprint
(`layout`), writing it (`write`: `record_run`, `write_recording`), reading it back (`read`:
`read_recording`, `check_rrd`). The entity tree, the blueprint and the determinism story
are in docs/visualization.md."""

from sim.outputs.kinds import RRD_NAME
from sim.outputs.recording.layout import default_blueprint, recording_ids
from sim.outputs.recording.read import (
    EntityData,
    Recording,
    check_rrd,
    is_recording_file,
    read_recording,
)
from sim.outputs.recording.write import record_run, write_recording

__all__ = [
    "RRD_NAME",
    "EntityData",
    "Recording",
    "check_rrd",
    "default_blueprint",
    "is_recording_file",
    "read_recording",
    "record_run",
    "recording_ids",
    "write_recording",
]
