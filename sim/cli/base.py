"""What every `auvsim` command shares: exit codes and the shape of a command."""

from __future__ import annotations

import argparse
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from sim.errors import InputError, Interrupted

EXIT_OK, EXIT_CHECK_FAILED, EXIT_BAD_INPUT, EXIT_DIVERGED = 0, 1, 2, 3
# 128 + the signal's number, as a shell reports a process its signal stopped.
EXIT_INTERRUPTED, EXIT_TERMINATED = 130, 143


class Terminated(Interrupted):
    """SIGTERM, raised like Ctrl-C's KeyboardInterrupt so that the same cleanup runs (the
    atomic writer removes its temporary files, the viewer stops its server); a real signal,
    which user code's own KeyboardInterrupt is not (sim/run/user_controller.py)."""


@dataclass(frozen=True)
class Command:
    """One subcommand: its name, its help line, how it configures its parser, its handler
    (which returns the exit code)."""

    name: str
    help: str
    configure: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace], int]


@contextmanager
def writing(path: Path, key: str) -> Iterator[None]:
    """Turn an operating-system error while writing the output `path` (a full disk, a path
    the system refuses) into bad input naming the option `key`; the atomic writer has then
    left nothing behind."""
    try:
        yield
    except OSError as exc:
        reason = exc.strerror or exc.__class__.__name__
        raise InputError(path, key, f"cannot be written: {reason}") from None
