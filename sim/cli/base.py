"""What every `auvsim` command shares: exit codes and the shape of a command."""

from __future__ import annotations

import argparse
import re
import shlex
import tomllib
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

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


# --- quick variants: --set KEY=VALUE and --duration S -----------------------------------------
# A `--set` key: TOML bare keys joined by dots (`controller.R.uT`).
_KEY_PART = re.compile(r"[A-Za-z0-9_-]+")
# A VALUE that is not TOML is taken as a string only when it cannot be read as anything else:
# it begins with a letter and holds only letters, digits and `_ - . /` (`pid`, `open_water`,
# `models/remus100`). Anything else must be TOML (`--set 'name="a b"'`).
_BARE_WORD = re.compile(r"[A-Za-z][A-Za-z0-9_./-]*")
DURATION_KEY = "run.duration_s"


@dataclass(frozen=True)
class Variant:
    """What `--set` and `--duration` give: the merged table of overrides (as a scenario file
    that `extends` the scenario would hold), each dotted key with the option that gave it (for
    errors), and the options as typed (the command line's words)."""

    table: dict[str, Any]
    options: dict[str, str]
    given: tuple[str, ...]

    def __bool__(self) -> bool:
        return bool(self.table)

    @property
    def text(self) -> str:
        """The options as a shell would take them again."""
        return shlex.join(self.given)


def add_variant_args(p: argparse.ArgumentParser, what: str = "the scenario") -> None:
    """`--set KEY=VALUE` (repeatable) and `--duration S`, over `what`."""
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help=f"override a key of {what} (dotted: run.duration_s=30, controller.R.uT=2.0); "
        "VALUE is TOML (a bare word such as pid is a string); repeatable; validated as the file",
    )
    p.add_argument(
        "--duration",
        default=None,
        metavar="S",
        help=f"run {what} for S seconds (--set {DURATION_KEY}=S); what it inherits past the "
        "end is left out, as with extends",
    )


def toml_value(text: str, option: str) -> Any:
    """A `--set` VALUE: a TOML value, or else a bare word (`_BARE_WORD`) as a string."""
    if "\n" in text or "\r" in text:
        raise InputError(None, option, "the value must be one line")
    try:
        doc = tomllib.loads(f"v = {text}")
    except tomllib.TOMLDecodeError:
        doc = None
    if doc is not None and set(doc) == {"v"}:
        return doc["v"]
    if _BARE_WORD.fullmatch(text):
        return text
    raise InputError(None, option, f"{text!r} is not a TOML value (quote a string: '\"...\"')")


def _put(table: dict[str, Any], parts: list[str], value: Any, option: str) -> None:
    for i, part in enumerate(parts[:-1]):
        inner = table.setdefault(part, {})
        if not isinstance(inner, dict):
            where = ".".join(parts[: i + 1])
            raise InputError(None, option, f"{where} is given a value by an earlier option")
        table = inner
    if parts[-1] in table:
        raise InputError(None, option, "given twice")
    table[parts[-1]] = value


def variant(args: argparse.Namespace) -> Variant:
    """The overrides of `--set` and `--duration`; bad ones are an `InputError` naming the
    option (`--set KEY`)."""
    table: dict[str, Any] = {}
    options: dict[str, str] = {}
    given: list[str] = []
    items = [(text, None) for text in args.overrides]
    if args.duration is not None:
        items.append((f"{DURATION_KEY}={args.duration}", "--duration"))
    for text, named in items:
        key, eq, value = text.partition("=")
        key = key.strip()
        option = named or f"--set {key}"
        if not eq or not key:
            raise InputError(None, named or "--set", f"{text!r}: expected KEY=VALUE")
        parts = key.split(".")
        if not all(_KEY_PART.fullmatch(p) for p in parts):
            raise InputError(None, option, "a key is names of letters, digits, _ and - joined by .")
        if key in options:
            raise InputError(None, option, f"given twice (also by {options[key]})")
        _put(table, parts, toml_value(value.strip(), option), option)
        options[key] = option
        given += ["--duration", args.duration] if named else ["--set", text]
    return Variant(table, options, tuple(given))


def blamed(exc: InputError, v: Variant) -> InputError:
    """An error of the scenario with the variant's overrides, naming the option that gave
    the key it is about (`--set run.duration_s`); one about another key says which options
    were given."""
    key = exc.key or ""
    owners = [k for k in v.options if key == k or key.startswith((k + ".", k + "["))]
    if owners:
        owner = max(owners, key=len)
        detail = exc.detail if key == owner else f"{key}: {exc.detail}"
        return InputError(exc.file, v.options[owner], detail)
    inner = [k for k in v.options if key and k.startswith(key + ".")]
    if inner:
        return InputError(exc.file, v.options[min(inner)], f"{key}: {exc.detail}")
    if key.startswith("--"):  # about another option (--out): not the variant's
        return exc
    return InputError(exc.file, exc.key, f"{exc.detail} (with {v.text})")


@contextmanager
def blaming(v: Variant) -> Iterator[None]:
    """Input errors raised inside named as `blamed` says, when there are overrides."""
    try:
        yield
    except InputError as exc:
        if not v:
            raise
        raise blamed(exc, v) from None
