"""The console script (sim/entry.py): it runs the command line and returns its exit code, and
a Ctrl-C while the command line is still being imported is one line and exit 130."""

from __future__ import annotations

import signal
import sys

from sim.entry import main


def test_the_script_is_the_command_line(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(sys, "argv", ["auvsim", "check", str(tmp_path / "none.toml")])
    assert main() == 2
    err = capsys.readouterr().err.strip()
    assert err == f"auvsim: error: {tmp_path / 'none.toml'}: scenario file not found"


def test_a_ctrl_c_during_the_import_is_one_line_and_exit_130(monkeypatch, capsys):
    class Interrupted:
        """What `from sim.cli import main` meets when Ctrl-C arrives during the import."""

        def __getattr__(self, name):
            raise KeyboardInterrupt

    monkeypatch.setitem(sys.modules, "sim.cli", Interrupted())
    assert main() == 128 + signal.SIGINT == 130
    captured = capsys.readouterr()
    assert captured.err == "auvsim: interrupted\n" and captured.out == ""
