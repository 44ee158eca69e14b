"""Errors that the CLI turns into exit codes.

`InputError` is bad input (exit code 2): its message is one line that names the file and the
key. `SimulationError` is a run that went wrong after it started (a diverging state, a MuJoCo
warning); the runner keeps the partial log and marks it as partial. `Interrupted` is a real
Ctrl-C (or SIGTERM) while `marked_interrupts` is in force, which tells it from a
`KeyboardInterrupt` that user code raised itself.
"""

from __future__ import annotations

import contextlib
import os
import signal
import threading
from collections.abc import Iterator
from pathlib import Path
from types import FrameType


def shown_path(file: str | Path) -> str:
    """A path as an error shows it, the same however it reached the error (typed by the user,
    resolved from an `extends`, made absolute by a default): relative to the current
    directory when it lies inside it, else absolute."""
    text = os.fspath(file)
    if not text:
        return text
    try:
        absolute = os.path.abspath(text)
        here = os.getcwd()
    except OSError:  # the current directory is gone: the path as it came
        return text
    if absolute == here:
        return "."
    if absolute.startswith(here.rstrip(os.sep) + os.sep):
        return os.path.relpath(absolute, here)
    return absolute


def printable(text: str) -> str:
    """`text` with its non-printable characters (a newline or a carriage return in a key of
    the input) escaped, so that a message stays one line."""
    if text.isprintable():
        return text
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


class InputError(ValueError):
    """Bad user input: one line naming the file and the key. `file` is shown by `shown_path`,
    `key` and `detail` are as given; the message escapes what would break the line."""

    def __init__(self, file: str | Path | None, key: str | None, message: str) -> None:
        self.file = shown_path(file) if file is not None else None
        self.key = key
        self.detail = message
        where = ": ".join(printable(part) for part in (self.file, key) if part)
        text = printable(message)
        super().__init__(f"{where}: {text}" if where else text)


class SimulationError(RuntimeError):
    """The simulation cannot go on (divergence, MuJoCo warning); `time_s` says when."""

    def __init__(self, message: str, *, time_s: float) -> None:
        self.time_s = time_s
        super().__init__(f"t = {time_s:.3f} s: {message}")


def one_line(exc: BaseException) -> str:
    """An exception's message on one line (library messages often span several)."""
    return " ".join(str(exc).split())


class Interrupted(KeyboardInterrupt):
    """A real interrupt: SIGINT (Ctrl-C) under `marked_interrupts`, or SIGTERM in the CLI
    (`sim.cli.base.Terminated`). A `KeyboardInterrupt` that is not one of these, under
    `marked_interrupts`, was raised by code, not by a signal."""


def raise_interrupted(signum: int, frame: FrameType | None) -> None:
    """The SIGINT handler of `marked_interrupts`: Python's own, with the marked exception."""
    raise Interrupted


def interrupts_marked() -> bool:
    """Whether a `KeyboardInterrupt` here can only be a real Ctrl-C if it is `Interrupted`:
    off the main thread (signals are handled on the main thread only), under
    `marked_interrupts`, or where SIGINT is ignored or left to the system (a sweep's
    worker). Elsewhere (Python's own handler, a caller's) the two cannot be told apart."""
    if threading.current_thread() is not threading.main_thread():
        return True
    handler = signal.getsignal(signal.SIGINT)
    return handler is raise_interrupted or handler in (signal.SIG_IGN, signal.SIG_DFL)


@contextlib.contextmanager
def marked_interrupts() -> Iterator[None]:
    """Inside, Ctrl-C raises `Interrupted`: installed on the main thread in place of Python's
    own handler only (a caller's own handler, or one already marked, is left alone), and put
    back after."""
    on_main = threading.current_thread() is threading.main_thread()
    if not on_main or signal.getsignal(signal.SIGINT) is not signal.default_int_handler:
        yield
        return
    signal.signal(signal.SIGINT, raise_interrupted)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, signal.default_int_handler)
