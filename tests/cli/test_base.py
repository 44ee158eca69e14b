"""What every `auvsim` command shares (sim/cli/base.py): the exit codes, `writing` turning
an operating-system error into bad input naming the option, and the installed console
script."""

from __future__ import annotations

import argparse
import errno
import math
import shutil
import signal
import subprocess
import sys

import pytest

from sim.cli import COMMANDS, build_parser
from sim.cli.base import (
    EXIT_BAD_INPUT,
    EXIT_CHECK_FAILED,
    EXIT_DIVERGED,
    EXIT_INTERRUPTED,
    EXIT_OK,
    EXIT_TERMINATED,
    Command,
    Terminated,
    blamed,
    toml_value,
    variant,
    writing,
)
from sim.errors import InputError, Interrupted


def test_console_script_is_installed(tmp_path):
    exe = shutil.which("auvsim")
    cmd = [exe] if exe else [sys.executable, "-m", "sim.cli"]
    done = subprocess.run([*cmd, "--help"], capture_output=True, text=True, check=False)
    assert done.returncode == 0
    assert "run" in done.stdout


def test_the_exit_codes():
    assert (EXIT_OK, EXIT_CHECK_FAILED, EXIT_BAD_INPUT, EXIT_DIVERGED) == (0, 1, 2, 3)
    assert (EXIT_INTERRUPTED, EXIT_TERMINATED) == (128 + signal.SIGINT, 128 + signal.SIGTERM)
    assert issubclass(Terminated, KeyboardInterrupt)
    # A real signal, which a user's controller's own KeyboardInterrupt is not.
    assert issubclass(Terminated, Interrupted)


def test_writing_turns_a_system_error_into_bad_input_naming_the_option(tmp_path):
    out = tmp_path / "run"
    with pytest.raises(InputError) as info, writing(out, "--out"):
        raise OSError(errno.ENOSPC, "No space left on device")
    assert str(info.value) == f"{out}: --out: cannot be written: No space left on device"
    with (
        pytest.raises(InputError, match=r"--rrd: cannot be written: PermissionError"),
        writing(out, "--rrd"),
    ):
        raise PermissionError()
    with pytest.raises(ValueError, match="not a system error"), writing(out, "--out"):
        raise ValueError("not a system error")  # anything else passes through


def test_every_command_has_a_name_help_and_handler():
    names = [c.name for c in COMMANDS]
    assert names == [
        "run",
        "gains",
        "check",
        "view",
        "plot",
        "export-mjcf",
        "mjview",
        "sweep",
        "tune",
        "vehicle",
    ]
    for c in COMMANDS:
        assert isinstance(c, Command) and c.help and callable(c.configure) and callable(c.run)
    with pytest.raises(SystemExit) as info:
        build_parser().parse_args(["no-such-command"])
    assert info.value.code == EXIT_BAD_INPUT


# --- quick variants: how a --set VALUE is read ----------------------------------------------
@pytest.mark.parametrize(
    ("text", "value"),
    [
        ("30", 30),
        ("90.0", 90.0),
        ("-1e-3", -0.001),
        ("[0.0, 0.0, 20.0]", [0.0, 0.0, 20.0]),
        ("true", True),
        ("inf", math.inf),
        ('"a b"', "a b"),
        ("{ uT = 2.0 }", {"uT": 2.0}),
        ("pid", "pid"),  # not TOML: a bare word is a string
        ("models/remus100", "models/remus100"),
        ("open_water", "open_water"),
    ],
)
def test_a_value_is_toml_and_else_a_bare_word_is_a_string(text, value):
    assert toml_value(text, "--set k") == value


@pytest.mark.parametrize("text", ["1.0.0", "[1,", "a b", "3 m", "x\ny = 1", ""])
def test_what_is_neither_toml_nor_a_bare_word_is_bad_input_naming_the_option(text):
    with pytest.raises(InputError, match=r"^--set k: "):
        toml_value(text, "--set k")


def test_the_options_merge_into_one_table_with_each_key_named_by_its_option():
    args = argparse.Namespace(
        overrides=["controller.R.uT=2.0", "controller.Q.z=3", "run.seed=4"], duration="5"
    )
    v = variant(args)
    assert v.table == {
        "controller": {"R": {"uT": 2.0}, "Q": {"z": 3}},
        "run": {"seed": 4, "duration_s": 5},
    }
    assert v.options["run.duration_s"] == "--duration"
    assert v.options["controller.R.uT"] == "--set controller.R.uT"
    assert v.text == (
        "--set controller.R.uT=2.0 --set controller.Q.z=3 --set run.seed=4 --duration 5"
    )
    # An error about a key inside one given names that option; about another, says which.
    err = blamed(InputError("s.toml", "controller.R.uT", "must be positive"), v)
    assert str(err) == "s.toml: --set controller.R.uT: must be positive"
    err = blamed(InputError("s.toml", "commands[0].t_s", "after the end"), v)
    assert str(err) == f"s.toml: commands[0].t_s: after the end (with {v.text})"
    assert not variant(argparse.Namespace(overrides=[], duration=None))
