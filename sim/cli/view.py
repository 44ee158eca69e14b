"""`auvsim view FILE.rrd [FILE2.rrd ...] [--web [--web-port P] [--grpc-port G]]`."""

from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path
from types import FrameType

from sim.cli.base import Command
from sim.errors import InputError
from sim.outputs.viewer import serve_web, view


def _port(text: str) -> int:
    port = int(text)
    if not 0 <= port <= 65535:
        raise argparse.ArgumentTypeError(f"{port} is not a TCP port (0 picks a free one)")
    return port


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


def _interrupt(signum: int, frame: FrameType | None) -> None:
    raise KeyboardInterrupt


def _view(args: argparse.Namespace) -> int:
    if not args.web:
        for option, port in (("--web-port", args.web_port), ("--grpc-port", args.grpc_port)):
            if port:
                raise InputError(None, option, "ports apply to the web viewer: add --web")
        return view(args.files)
    # SIGTERM stops the server as cleanly as Ctrl-C does, instead of orphaning it.
    previous = signal.signal(signal.SIGTERM, _interrupt)
    try:
        code = serve_web(
            args.files,
            web_port=args.web_port,
            grpc_port=args.grpc_port,
            on_ready=lambda url: print(f"web viewer: {url}  (Ctrl-C stops it)", flush=True),
        )
    finally:
        signal.signal(signal.SIGTERM, previous)
    print("auvsim: web viewer stopped", file=sys.stderr)
    return code


COMMAND = Command(
    "view",
    "open .rrd recordings in the Rerun viewer (native, or --web in a browser on 127.0.0.1)",
    _args,
    _view,
)
