"""Opening recordings in the Rerun viewer, native or in a browser, bound to 127.0.0.1.

The Rerun CLI listens on 0.0.0.0 unless told otherwise (its gRPC server, which the native
viewer also starts, and the web server), so every command here passes `--bind 127.0.0.1`:
recordings are served to this machine only. The viewer is the `rerun` binary shipped in the
rerun-sdk wheel (`rerun_cli/rerun`), run directly rather than through its Python wrapper so
that stopping it stops the server. On Linux the server is also told to die with `auvsim`
(`PR_SET_PDEATHSIG`), so that even a killed `auvsim` leaves no server running.

Stopping is quick: the viewer gets SIGINT's default disposition whatever `auvsim` inherited
(a shell starts background jobs with SIGINT ignored, and an ignored signal stays ignored
across `exec`), and waiting for it is a poll, not `Popen.wait()`, which on a Ctrl-C first
waits another quarter of a second for the child by itself.
"""

from __future__ import annotations

import ctypes
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from urllib.parse import quote

from sim.errors import InputError
from sim.outputs.recording import check_rrd

BIND_ADDRESS = "127.0.0.1"
# How long the web server may take to start listening, and to stop after Ctrl-C (s).
_START_TIMEOUT_S = 30.0
_STOP_TIMEOUT_S = 10.0
_POLL_S = 0.05
# The viewer stops within milliseconds of its SIGINT: a finer poll while it does.
_STOP_POLL_S = 0.005


def rerun_executable() -> str:
    """The Rerun viewer binary: $RERUN_CLI_PATH, the one in the rerun-sdk wheel, or `rerun`
    on PATH."""
    override = os.environ.get("RERUN_CLI_PATH")
    if override:
        return override
    try:
        import rerun_cli

        bundled = Path(rerun_cli.__file__).parent / ("rerun.exe" if os.name == "nt" else "rerun")
        if bundled.is_file():
            return str(bundled)
    except ImportError:
        pass
    found = shutil.which("rerun")
    if found is None:
        raise InputError(None, None, "the Rerun viewer is not installed (pip install rerun-sdk)")
    return found


_PR_SET_PDEATHSIG = 1


def _die_with_parent() -> None:
    """In the viewer's process, before it runs: SIGKILL when its parent (auvsim) dies, and
    SIGINT's default disposition (an ignored one is inherited, and would make our stop a
    no-op)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    try:
        ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    except (OSError, AttributeError):
        pass


def _restore_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _popen(cmd: list[str], **kwargs) -> subprocess.Popen:
    if sys.platform.startswith("linux"):
        kwargs["preexec_fn"] = _die_with_parent
    elif os.name != "nt":
        kwargs["preexec_fn"] = _restore_sigint
    return subprocess.Popen(cmd, **kwargs)


def wait(proc: subprocess.Popen) -> int:
    """`proc`'s exit code once it exits. A poll, so that a KeyboardInterrupt (Ctrl-C, or
    SIGTERM in the CLI) leaves at once: `Popen.wait()` would first wait 0.25 s more."""
    while proc.poll() is None:
        time.sleep(_POLL_S)
    return int(proc.returncode)


def free_port() -> int:
    """A TCP port that is free on 127.0.0.1 right now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((BIND_ADDRESS, 0))
        return int(s.getsockname()[1])


def port_taken(port: int) -> bool:
    """Whether TCP `port` on 127.0.0.1 is held by a server now (it cannot be bound). A port
    whose last connection is closing (TIME_WAIT) is not taken: the viewer's servers reuse it,
    as this probe does."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind((BIND_ADDRESS, port))
        except OSError:
            return True
    return False


def _taken_error(ports: Sequence[tuple[str, int]], why: str) -> InputError | None:
    """The error naming the first option whose port is taken, or None if none is."""
    for option, port in ports:
        if port_taken(port):
            return InputError(None, option, f"port {port} on {BIND_ADDRESS} is in use{why}")
    return None


def web_url(web_port: int, grpc_port: int) -> str:
    """The page that opens the web viewer connected to the recordings' gRPC server."""
    proxy = f"rerun+http://{BIND_ADDRESS}:{grpc_port}/proxy"
    return f"http://{BIND_ADDRESS}:{web_port}/?url={quote(proxy, safe='')}"


def viewer_command(
    files: Sequence[str | Path],
    *,
    web: bool = False,
    web_port: int = 0,
    grpc_port: int = 0,
) -> list[str]:
    """The `rerun` command line that opens `files` (natively, or served on `web_port`
    with the data on `grpc_port`), bound to 127.0.0.1. Ports must be given for `web`."""
    cmd = [rerun_executable(), "--bind", BIND_ADDRESS]
    if web:
        if not (web_port and grpc_port):
            raise ValueError("`web_port` and `grpc_port` must be set for the web viewer")
        # --serve-web hosts the viewer and the data without opening a browser here.
        cmd += ["--serve-web", "--web-viewer-port", str(web_port), "--port", str(grpc_port)]
    return [*cmd, *(str(Path(f)) for f in files)]


def display_problem() -> str | None:
    """Why a native window cannot open here (no display on Linux), or None."""
    if sys.platform.startswith("linux") and not (
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    ):
        return "no display here ($DISPLAY and $WAYLAND_DISPLAY are unset)"
    return None


def _checked(files: Sequence[str | Path]) -> list[Path]:
    if not files:
        raise InputError(None, "FILE", "give at least one .rrd file")
    return [check_rrd(f) for f in files]


def view(files: Sequence[str | Path]) -> int:
    """Open `files` in the native viewer and wait until it is closed; its exit code. Without
    a display: `InputError` pointing to the web viewer."""
    checked = _checked(files)
    problem = display_problem()
    if problem:
        names = " ".join(str(f) for f in checked)
        raise InputError(
            None,
            "view",
            f"{problem}: the native viewer needs one; serve the web viewer instead: "
            f"auvsim view --web {names}",
        )
    cmd = viewer_command(checked)
    proc = _popen(cmd)
    try:
        return wait(proc)
    except KeyboardInterrupt:
        _stop(proc)
        return 0
    finally:
        if proc.poll() is None:
            _stop(proc)


def _listening(port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.settimeout(_POLL_S)
        return s.connect_ex((BIND_ADDRESS, port)) == 0


def _stop(proc: subprocess.Popen) -> int:
    """Ask the viewer to stop (SIGINT, as Ctrl-C would), then insist."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT if os.name != "nt" else signal.SIGTERM)
        deadline = time.monotonic() + _STOP_TIMEOUT_S
        while proc.poll() is None and time.monotonic() < deadline:
            time.sleep(_STOP_POLL_S)
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return int(proc.returncode)


@contextmanager
def web_server(
    files: Sequence[str | Path], *, web_port: int = 0, grpc_port: int = 0
) -> Iterator[tuple[str, subprocess.Popen]]:
    """Serve `files` to a browser on 127.0.0.1 for the block: yields the page's URL, once
    both servers listen, and the server's process; stopped when the block ends, however it
    ends. Port 0 picks a free port."""
    paths = _checked(files)
    web_port = web_port or free_port()
    grpc_port = grpc_port or free_port()
    if web_port == grpc_port:
        raise InputError(None, "--web-port", "must differ from --grpc-port")
    # Each port checked before the server starts, so that a taken one is blamed on its own
    # option (the server's exit says only that some address was in use); and a port held by
    # another server would pass the listening probe below as if it were the viewer's.
    ports = (("--web-port", web_port), ("--grpc-port", grpc_port))
    taken = _taken_error(ports, "")
    if taken is not None:
        raise taken
    cmd = viewer_command(paths, web=True, web_port=web_port, grpc_port=grpc_port)
    # The server's own log goes to stderr; stdout carries only our one line, the URL.
    proc = _popen(cmd, stdout=sys.stderr)
    try:
        deadline = time.monotonic() + _START_TIMEOUT_S
        while not (_listening(web_port) and _listening(grpc_port)):
            if proc.poll() is not None:
                stopped = f"the viewer stopped at start (exit code {proc.returncode})"
                # Taken since the check above: the server's own ports are free again now.
                raise _taken_error(ports, f": {stopped}") or InputError(None, "--web", stopped)
            if time.monotonic() > deadline:
                raise InputError(None, "--web", "the web viewer did not start listening")
            time.sleep(_POLL_S)
        yield web_url(web_port, grpc_port), proc
    finally:
        if proc.poll() is None:
            _stop(proc)


def serve_web(
    files: Sequence[str | Path],
    *,
    web_port: int = 0,
    grpc_port: int = 0,
    on_ready: Callable[[str], None] | None = None,
) -> int:
    """Serve `files` to a browser on 127.0.0.1 until Ctrl-C (or the server exits).

    Port 0 picks a free port. `on_ready(url)` is called once both servers listen. Returns 0
    after a clean stop on Ctrl-C, else the server's exit code."""
    try:
        with web_server(files, web_port=web_port, grpc_port=grpc_port) as (url, proc):
            if on_ready is not None:
                on_ready(url)
            return wait(proc)
    except KeyboardInterrupt:
        return 0
