"""`auvsim view FILE.rrd [FILE2.rrd ...] [--web [--web-port P] [--grpc-port G]]
[--screenshot FILE.png [--wait S] [--size WxH]]`."""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import sys
from collections.abc import Iterator
from pathlib import Path
from types import FrameType

from sim.cli.base import Command
from sim.errors import InputError
from sim.outputs.screenshot import DEFAULT_SIZE, DEFAULT_WAIT_S, screenshot
from sim.outputs.viewer import serve_web, view

# Decision: the page sizes a screenshot may have (CSS pixels): below the smaller the viewer's
# panels do not fit; above the larger Chromium's software renderer runs out of memory.
_SIZE_RANGE = (200, 8192)


def _port(text: str) -> int:
    port = int(text)
    if not 0 <= port <= 65535:
        raise argparse.ArgumentTypeError(f"{port} is not a TCP port (0 picks a free one)")
    return port


def _size(text: str) -> tuple[int, int]:
    parts = text.lower().split("x")
    low, high = _SIZE_RANGE
    try:
        width, height = (int(p) for p in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not WIDTHxHEIGHT (1600x1000)") from None
    if not (low <= width <= high and low <= height <= high):
        raise argparse.ArgumentTypeError(f"{text}: each side must be {low} to {high} pixels")
    return width, height


def _seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number of seconds") from None
    if not value >= 0.0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"{text}: must be a finite number of seconds >= 0")
    return value


def _args(p: argparse.ArgumentParser) -> None:
    p.add_argument("files", type=Path, nargs="+", metavar="FILE.rrd", help="recordings to open")
    p.add_argument(
        "--web",
        action="store_true",
        help="serve the web viewer on 127.0.0.1 and print its URL (Ctrl-C stops it)",
    )
    p.add_argument(
        "--web-port", type=_port, default=0, help="port of the web page (default: a free port)"
    )
    p.add_argument(
        "--grpc-port", type=_port, default=0, help="port of the data server (default: a free port)"
    )
    p.add_argument(
        "--screenshot",
        type=Path,
        metavar="FILE.png",
        help="write one PNG of the web viewer (headless Chromium) and exit",
    )
    p.add_argument(
        "--wait",
        type=_seconds,
        metavar="S",
        help=f"with --screenshot: seconds to let the data render once the viewer shows "
        f"(default {DEFAULT_WAIT_S:g})",
    )
    p.add_argument(
        "--size",
        type=_size,
        metavar="WxH",
        help="with --screenshot: the page's size in pixels (default "
        f"{DEFAULT_SIZE[0]}x{DEFAULT_SIZE[1]})",
    )


# The signal that stopped the viewer, if one did.
_signalled: list[int] = []


def _interrupt(signum: int, frame: FrameType | None) -> None:
    _signalled.append(signum)
    raise KeyboardInterrupt


def _the_program() -> bool:
    """Whether this process is `auvsim` itself (the console script or `python -m sim.cli`),
    not a Python program that calls `main()`."""
    spec = getattr(sys.modules.get("__main__"), "__spec__", None)
    return (spec is not None and spec.name == "sim.cli.__main__") or Path(
        sys.argv[0]
    ).name == "auvsim"


def _exit_now_if_signalled(code: int) -> int:
    """After a signal stopped the viewer, end the process at once: the viewer is stopped and
    nothing is left to write, but the interpreter's own shutdown, with rerun's native module
    loaded, took 0.4-0.9 s on two busy cores, which a user waiting for the prompt, or a
    supervisor's SIGTERM timeout, should not wait for."""
    if _signalled and _the_program():
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    return code


@contextlib.contextmanager
def _stoppable(signals: tuple[int, ...] = (signal.SIGINT, signal.SIGTERM)) -> Iterator[None]:
    """SIGINT and SIGTERM both stop the viewer, as Ctrl-C does, whatever dispositions were
    inherited: a shell starts a background job with SIGINT ignored, which would otherwise
    leave `kill -INT` without effect."""
    _signalled.clear()
    try:
        previous = {s: signal.signal(s, _interrupt) for s in signals}
    except ValueError:  # not the main thread: signals are not ours to handle
        yield
        return
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


def _view(args: argparse.Namespace) -> int:
    if args.screenshot is None:
        for option in ("--wait", "--size"):
            if getattr(args, option[2:]) is not None:
                raise InputError(None, option, "applies to a screenshot: add --screenshot FILE.png")
    if not (args.web or args.screenshot):
        for option, port in (("--web-port", args.web_port), ("--grpc-port", args.grpc_port)):
            if port:
                raise InputError(None, option, "ports apply to the web viewer: add --web")
        with _stoppable():
            code = view(args.files)
        return _exit_now_if_signalled(code)
    if args.screenshot is not None:
        # Ctrl-C stops it even in the background; SIGTERM is the CLI's own (exit 143).
        with _stoppable((signal.SIGINT,)):
            out = screenshot(
                args.files,
                args.screenshot,
                size=args.size or DEFAULT_SIZE,
                wait_s=DEFAULT_WAIT_S if args.wait is None else args.wait,
                web_port=args.web_port,
                grpc_port=args.grpc_port,
            )
        print(f"screenshot: {out}", flush=True)
        return 0
    with _stoppable():
        code = serve_web(
            args.files,
            web_port=args.web_port,
            grpc_port=args.grpc_port,
            on_ready=lambda url: print(f"web viewer: {url}  (Ctrl-C stops it)", flush=True),
        )
    print("auvsim: web viewer stopped", file=sys.stderr)
    return _exit_now_if_signalled(code)


COMMAND = Command(
    "view",
    "open .rrd recordings in the Rerun viewer (native, or --web in a browser on 127.0.0.1, "
    "or --screenshot one PNG of it)",
    _args,
    _view,
)
