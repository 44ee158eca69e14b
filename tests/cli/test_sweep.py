"""`auvsim sweep` (sim/cli/sweep.py): Ctrl-C keeps the finished chunks and says how to
resume; what it prints."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

from sim.api import sweep
from sim.outputs.sweep_files import CHUNKS_DIR, WORK_DIR
from tests.conftest import ROOT


def test_ctrl_c_on_the_command_line_keeps_the_finished_chunks(sweep_dir, sweep_reference):
    _, table = sweep_reference
    out = sweep_dir / "sigint"
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    cmd = [
        sys.executable,
        "-m",
        "sim.cli",
        "sweep",
        str(sweep_dir / "mc.toml"),
        "--out",
        str(out),
        "--workers",
        "2",
        "--chunk-size",
        "1",
    ]
    proc = subprocess.Popen(
        cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    try:
        deadline = time.monotonic() + 120
        while not list((out / WORK_DIR / CHUNKS_DIR).glob("*.parquet")) and proc.poll() is None:
            assert time.monotonic() < deadline, "no chunk finished"
            time.sleep(0.05)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    if proc.returncode == 0:
        pytest.skip("the sweep finished before the interrupt arrived")
    assert proc.returncode == 130, err
    assert "--resume" in err and "runs kept in" in err
    kept = list((out / WORK_DIR / CHUNKS_DIR).glob("*.parquet"))
    # At least the chunk seen before the interrupt (the rest may have finished meanwhile:
    # the runs are short); resuming completes the same table.
    assert 1 <= len(kept) <= 4
    assert sweep(sweep_dir / "mc.toml", out=out, workers=1, resume=True).equals(table)
