"""The errors the CLI turns into exit codes (sim/errors.py): `InputError`'s one line naming
the file and the key, `SimulationError`'s time, and messages kept on one line."""

from __future__ import annotations

import signal
import threading
from pathlib import Path

import pytest

from sim.errors import (
    InputError,
    Interrupted,
    SimulationError,
    interrupts_marked,
    marked_interrupts,
    one_line,
    printable,
    raise_interrupted,
    shown_path,
)


def test_an_input_error_names_the_file_and_the_key_in_that_order():
    err = InputError(Path("scenarios/a.toml"), "run.dt_s", "must be a finite number")
    assert str(err) == "scenarios/a.toml: run.dt_s: must be a finite number"
    assert (err.file, err.key) == ("scenarios/a.toml", "run.dt_s")
    assert err.detail == "must be a finite number"
    assert isinstance(err, ValueError)
    # Either part may be missing; the message never starts with a separator.
    assert str(InputError(None, "--out", "exists")) == "--out: exists"
    assert str(InputError("f.toml", None, "not found")) == "f.toml: not found"
    assert str(InputError(None, None, "bad")) == "bad"
    assert InputError(None, None, "bad").file is None


def test_an_input_error_stays_one_line_whatever_the_key_holds():
    err = InputError("f.toml", "initial.a\r\nb", "unknown key\nreally")
    assert str(err) == r"f.toml: initial.a\r\nb: unknown key\nreally"
    assert "\n" not in str(err) and "\r" not in str(err)
    # The fields keep what was given: only the message is escaped.
    assert err.key == "initial.a\r\nb" and err.detail == "unknown key\nreally"
    with pytest.raises(InputError, match=r"^f\.toml: k: v$"):
        raise InputError("f.toml", "k", "v")


@pytest.mark.parametrize(
    ("text", "shown"),
    [
        ("plain text", "plain text"),
        ("tab\there", r"tab\there"),
        ("nul\x00", r"nul\x00"),
        ("é ü ψ", "é ü ψ"),  # printable non-ASCII is kept as it is
    ],
)
def test_printable_escapes_only_what_is_not_printable(text, shown):
    assert printable(text) == shown
    assert printable(printable(text)) == shown  # the escaped text is printable: unchanged


def test_a_simulation_error_says_when_to_the_millisecond():
    err = SimulationError("diverged: speed 1e3 m/s", time_s=1.23456)
    assert str(err) == "t = 1.235 s: diverged: speed 1e3 m/s"
    assert err.time_s == 1.23456
    assert isinstance(err, RuntimeError) and not isinstance(err, ValueError)


def test_one_line_joins_a_multi_line_message_with_single_spaces():
    assert one_line(ValueError("first line\n  second\tline\n\nthird ")) == (
        "first line second line third"
    )
    assert one_line(RuntimeError("")) == ""


def test_a_path_is_shown_the_same_however_it_came(tmp_path, monkeypatch):
    """Inside the current directory relative, outside it absolute, typed or resolved."""
    (tmp_path / "work" / "sub").mkdir(parents=True)
    monkeypatch.chdir(tmp_path / "work")
    inside = tmp_path / "work" / "sub" / "a.toml"
    assert shown_path(inside) == shown_path("sub/a.toml") == shown_path("./sub/../sub/a.toml")
    assert shown_path(inside) == "sub/a.toml"
    assert shown_path(tmp_path / "work") == shown_path(".") == "."
    outside = tmp_path / "b.toml"
    assert shown_path("../b.toml") == shown_path(outside) == str(outside)
    # A sibling whose name starts like the current directory's is outside it.
    assert shown_path(tmp_path / "workshop" / "c.toml") == str(tmp_path / "workshop" / "c.toml")
    err = InputError(inside, "run.duration_s", "must be positive")
    assert str(err) == "sub/a.toml: run.duration_s: must be positive"


def test_under_marked_interrupts_ctrl_c_raises_the_marked_interrupt():
    """Python's own SIGINT handler is replaced inside, and put back after: Ctrl-C raises
    `Interrupted` (a KeyboardInterrupt), which a KeyboardInterrupt raised by code is not."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        assert not interrupts_marked()  # Python's own: a signal's and code's look the same
        with marked_interrupts():
            assert signal.getsignal(signal.SIGINT) is raise_interrupted and interrupts_marked()
            with marked_interrupts():  # nested: left as it is, not undone by the inner one
                pass
            assert signal.getsignal(signal.SIGINT) is raise_interrupted
            with pytest.raises(Interrupted) as real:
                signal.raise_signal(signal.SIGINT)
            assert isinstance(real.value, KeyboardInterrupt)
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    finally:
        signal.signal(signal.SIGINT, previous)


def test_a_callers_own_sigint_handler_is_left_alone():
    def mine(signum, frame):
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGINT, mine)
    try:
        with marked_interrupts():
            assert signal.getsignal(signal.SIGINT) is mine
            assert not interrupts_marked()  # its KeyboardInterrupt may be a real Ctrl-C
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # a sweep's worker
        assert interrupts_marked()  # ignored: no KeyboardInterrupt comes from a signal
    finally:
        signal.signal(signal.SIGINT, previous)


def test_off_the_main_thread_no_keyboard_interrupt_is_a_signals():
    """Python handles signals on the main thread only."""
    seen = []
    thread = threading.Thread(target=lambda: seen.append(interrupts_marked()))
    with marked_interrupts():  # does nothing there either
        thread.start()
        thread.join()
    assert seen == [True]


@pytest.mark.parametrize("handler", [signal.SIG_DFL, signal.SIG_IGN], ids=["default", "ignored"])
def test_where_ctrl_c_raises_nothing_every_keyboard_interrupt_is_codes(handler):
    """SIGINT left to the system (it ends the process: no KeyboardInterrupt) or ignored (a
    sweep's worker): a KeyboardInterrupt there can only have been raised by code."""
    previous = signal.signal(signal.SIGINT, handler)
    try:
        assert interrupts_marked()
    finally:
        signal.signal(signal.SIGINT, previous)
