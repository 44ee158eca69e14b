"""`auvsim gains` (sim/cli/gains.py): the gains and the spectral radius at a speed, bad
speeds, and a closed pipe."""

from __future__ import annotations

import os
import re
import sys

from sim.cli import main


def test_a_closed_pipe_is_not_an_error(monkeypatch):
    """`auvsim gains | head -1`: the reader is gone, so writing fails with EPIPE; the CLI
    stops quietly with exit code 0 instead of a traceback."""
    read_end, write_end = os.pipe()
    os.close(read_end)
    closed = os.fdopen(write_end, "w", buffering=1)  # line-buffered: the first print fails
    monkeypatch.setattr(sys, "stdout", closed)
    try:
        assert main(["gains"]) == 0
    finally:
        monkeypatch.undo()
        closed.close()


def test_gains_command(capsys):
    assert main(["gains", "--speed", "1.0"]) == 0
    out = capsys.readouterr().out
    assert "K_x (eq. 18)" in out and "K_i (eq. 19)" in out
    radius = float(re.search(r"spectral radius ([0-9.]+)", out).group(1))
    assert 0.9 < radius < 1.0
    capsys.readouterr()
    for speed in ("-1", "0", "nan", "1e9", "2.01"):
        assert main(["gains", "--speed", speed]) == 2
        err = capsys.readouterr().err.strip()
        # The design speed is at fault, not the weights: the top speed n_max u0/n0 = 2 m/s.
        assert err.startswith("auvsim: error: --speed: "), err
        assert "0 < U <= 2 m/s, the top speed" in err and len(err.splitlines()) == 1
    assert main(["gains", "--speed", "2"]) == 0  # the top speed itself is a steady speed
