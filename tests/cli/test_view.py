"""`auvsim view` (sim/cli/view.py): bad files and ports are exit 2 with one line; `--web`
serves only on loopback, prints its URL and stops cleanly, and a killed auvsim leaves no
server running."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
import urllib.request

import pytest

from sim.cli import main
from sim.outputs.recording import record_run
from sim.run.runner import run_scenario
from sim.run.scenario import load_scenario
from tests.conftest import ROOT, SCENARIOS
from tests.rerun_env import (
    URL,
    listening_of,
    listening_sockets,
    process_tree,
    read_line,
    viewer_env,
)

linux_only = pytest.mark.skipif(not os.path.exists("/proc/net/tcp"), reason="reads /proc/net")


@pytest.fixture(scope="module")
def rrd(tmp_path_factory):
    result = run_scenario(load_scenario(SCENARIOS / "open_loop_cruise.toml"))
    return record_run(result, tmp_path_factory.mktemp("rrd") / "cruise.rrd")


def _view(*args: str) -> int:
    try:
        return main(["view", *args])
    except SystemExit as exc:  # argparse's own usage errors
        return int(exc.code)


@pytest.mark.parametrize(
    ("name", "content", "needle"),
    [
        ("none.rrd", None, "none.rrd: recording not found"),
        ("notes.txt", b"hello", "notes.txt: not an .rrd file"),
        ("garbage.rrd", b"not a recording", "garbage.rrd: not a Rerun recording"),
    ],
    ids=["missing", "not-rrd", "garbage"],
)
@pytest.mark.parametrize("web", [False, True], ids=["native", "web"])
def test_bad_file_exits_2_with_one_line(tmp_path, capsys, name, content, needle, web):
    path = tmp_path / name
    if content is not None:
        path.write_bytes(content)
    assert _view(*(["--web"] if web else []), str(path)) == 2
    err = capsys.readouterr().err.strip()
    assert needle in err and len(err.splitlines()) == 1


def test_bad_ports_exit_2(rrd, capsys):
    assert _view("--web", "--web-port", "70000", str(rrd)) == 2
    assert "is not a TCP port" in capsys.readouterr().err
    assert _view("--web", "--web-port", "9105", "--grpc-port", "9105", str(rrd)) == 2
    assert "--web-port: must differ from --grpc-port" in capsys.readouterr().err
    for option in ("--grpc-port", "--web-port"):
        assert _view(option, "9105", str(rrd)) == 2
        assert f"{option}: ports apply to the web viewer: add --web" in capsys.readouterr().err


@pytest.mark.parametrize("option", ["--grpc-port", "--web-port"])
def test_a_taken_port_is_blamed_on_its_own_option(rrd, capsys, option):
    """A port another server listens on (this test's, on 127.0.0.1): exit 2 naming the
    option that gave it, before any viewer starts."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as held:
        held.bind(("127.0.0.1", 0))
        held.listen()
        port = held.getsockname()[1]
        assert _view("--web", option, str(port), str(rrd)) == 2
    err = capsys.readouterr().err.strip()
    assert err == f"auvsim: error: {option}: port {port} on 127.0.0.1 is in use"


@linux_only
def test_web_viewer_listens_on_127_0_0_1_only_and_stops_on_ctrl_c(rrd, tmp_path):
    log = (tmp_path / "stderr.txt").open("w")
    proc = subprocess.Popen(
        [sys.executable, "-m", "sim.cli", "view", "--web", str(rrd)],
        stdout=subprocess.PIPE,
        stderr=log,
        text=True,
        env=viewer_env(tmp_path),
        cwd=ROOT,
        # The default SIGINT disposition, whatever the parent ignores; its own group, so that
        # the rerun server it starts can be killed with it.
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
        start_new_session=True,
    )
    try:
        line = read_line(proc, timeout_s=60.0)
        match = URL.search(line)
        assert match, (line, (tmp_path / "stderr.txt").read_text()[-2000:])
        web_port, grpc_port = int(match[1]), int(match[2])
        tree = process_tree(proc.pid)
        assert len(tree) >= 2  # auvsim and the rerun server it started
        bound = listening_of(proc.pid)
        # Both servers are up, and every socket the tree listens on is on loopback.
        assert {p for _, p in bound} >= {web_port, grpc_port}
        assert {addr for addr, _ in bound} == {"127.0.0.1"}, bound
        everywhere = listening_sockets().values()
        assert not [
            a for a, p in everywhere if p in (web_port, grpc_port) and a in ("0.0.0.0", "::")
        ]
        with urllib.request.urlopen(f"http://127.0.0.1:{web_port}/", timeout=10) as page:
            assert page.status == 200
            assert "<title>Rerun Viewer</title>" in page.read().decode()
        proc.send_signal(signal.SIGINT)  # what Ctrl-C sends
        assert proc.wait(timeout=30) == 0
        # auvsim stopped the server itself, before the group is killed below.
        assert not any(os.path.exists(f"/proc/{pid}") for pid in tree - {proc.pid})
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)  # whatever is left of the group
        except ProcessLookupError:
            pass
        proc.wait()
        log.close()
    assert "web viewer stopped" in (tmp_path / "stderr.txt").read_text()
    gone = {p for _, p in listening_sockets().values()}
    assert web_port not in gone and grpc_port not in gone


@linux_only
def test_a_killed_auvsim_leaves_no_server_running(rrd, tmp_path):
    """SIGKILL cannot be caught: the rerun server dies with its parent (PR_SET_PDEATHSIG)."""
    log = (tmp_path / "stderr.txt").open("w")
    proc = subprocess.Popen(
        [sys.executable, "-m", "sim.cli", "view", "--web", str(rrd)],
        stdout=subprocess.PIPE,
        stderr=log,
        text=True,
        env=viewer_env(tmp_path),
        cwd=ROOT,
        start_new_session=True,
    )
    try:
        assert URL.search(read_line(proc, timeout_s=60.0))
        server = process_tree(proc.pid) - {proc.pid}
        assert server
        proc.kill()  # not the group: only auvsim
        proc.wait()
        deadline = time.monotonic() + 10.0
        while any(_alive(pid) for pid in server) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not any(_alive(pid) for pid in server)
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        proc.wait()
        log.close()


def _alive(pid: int) -> bool:
    """A live process (not a zombie waiting for its reaper)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


# --- stopping: both viewers within 1 s of SIGINT or SIGTERM, foreground or background ------

STOP_WITHIN_S = 1.0


def _start(cmd: list[str], tmp_path, env: dict[str, str], background: bool) -> subprocess.Popen:
    """`cmd` in its own process group, with SIGINT's default disposition, or ignored as a
    shell leaves it for a job started with `&`."""
    disposition = signal.SIG_IGN if background else signal.SIG_DFL
    return subprocess.Popen(
        cmd,
        stdout=subprocess.PIPE,
        stderr=(tmp_path / "stderr.txt").open("w"),
        text=True,
        env=env,
        cwd=ROOT,
        preexec_fn=lambda: signal.signal(signal.SIGINT, disposition),
        start_new_session=True,
    )


def _stop_time(proc: subprocess.Popen, signum: int) -> tuple[float, int | None]:
    """Seconds from `signum` until `proc` exits (capped a little above the limit), and its
    exit code (None if it did not exit)."""
    sent = time.monotonic()
    proc.send_signal(signum)
    try:
        code = proc.wait(timeout=STOP_WITHIN_S + 4.0)
    except subprocess.TimeoutExpired:
        code = None
    return time.monotonic() - sent, code


def _kill(proc: subprocess.Popen) -> None:
    try:
        os.killpg(proc.pid, signal.SIGKILL)  # whatever is left of the group
    except ProcessLookupError:
        pass
    proc.wait()


SIGNALS = pytest.mark.parametrize(
    "signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"]
)
PLACES = pytest.mark.parametrize("background", [False, True], ids=["foreground", "background"])


@linux_only
@SIGNALS
@PLACES
def test_the_web_viewer_stops_within_1_s(rrd, tmp_path, signum, background):
    cmd = [sys.executable, "-m", "sim.cli", "view", "--web", str(rrd)]
    proc = _start(cmd, tmp_path, viewer_env(tmp_path), background)
    try:
        assert URL.search(read_line(proc, timeout_s=60.0))
        server = process_tree(proc.pid) - {proc.pid}
        assert server
        took, code = _stop_time(proc, signum)
        assert not any(_alive(pid) for pid in server)
    finally:
        _kill(proc)
    assert code == 0, (tmp_path / "stderr.txt").read_text()[-2000:]
    assert took < STOP_WITHIN_S
    assert "web viewer stopped" in (tmp_path / "stderr.txt").read_text()


@linux_only
@SIGNALS
@PLACES
def test_the_native_viewer_stops_within_1_s(rrd, tmp_path, signum, background):
    """The native viewer (here a stand-in that waits as a window would: the machine has no
    display) and auvsim stop together."""
    stand_in = tmp_path / "rerun"
    stand_in.write_text("#!/bin/sh\nexec sleep 600\n")
    stand_in.chmod(0o755)
    env = {**viewer_env(tmp_path), "RERUN_CLI_PATH": str(stand_in), "DISPLAY": ":99"}
    proc = _start([sys.executable, "-m", "sim.cli", "view", str(rrd)], tmp_path, env, background)
    try:
        deadline = time.monotonic() + 60.0
        viewer = set()
        while not viewer and time.monotonic() < deadline and proc.poll() is None:
            viewer = {p for p in process_tree(proc.pid) - {proc.pid} if _is_sleep(p)}
            time.sleep(0.05)
        assert viewer, (tmp_path / "stderr.txt").read_text()[-2000:]
        took, code = _stop_time(proc, signum)
        assert not any(_alive(pid) for pid in viewer)
    finally:
        _kill(proc)
    assert code == 0
    assert took < STOP_WITHIN_S


def _is_sleep(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/comm") as f:
            return f.read().strip() == "sleep"
    except OSError:
        return False


# --- --screenshot's options --------------------------------------------------------------


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--wait", "3"], "--wait: applies to a screenshot: add --screenshot FILE.png"),
        (["--size", "800x600"], "--size: applies to a screenshot: add --screenshot FILE.png"),
        (["--screenshot", "a.png", "--size", "800"], "'800' is not WIDTHxHEIGHT (1600x1000)"),
        (["--screenshot", "a.png", "--size", "100x600"], "100x600: each side must be 200 to"),
        (["--screenshot", "a.png", "--wait", "-1"], "-1: must be a finite number of seconds"),
        (["--screenshot", "a.png", "--wait", "soon"], "'soon' is not a number of seconds"),
    ],
    ids=["wait-alone", "size-alone", "size-one-side", "size-small", "wait-negative", "wait-word"],
)
def test_bad_screenshot_options_exit_2(rrd, tmp_path, capsys, args, needle):
    args = [str(tmp_path / a) if a == "a.png" else a for a in args]
    assert _view(*args, str(rrd)) == 2
    assert needle in capsys.readouterr().err
    assert not (tmp_path / "a.png").exists()


def test_a_screenshot_without_chromium_is_one_line_exit_2(rrd, tmp_path, capsys, monkeypatch):
    monkeypatch.delenv("AUVSIM_CHROMIUM", raising=False)
    monkeypatch.setenv("PATH", str(tmp_path))  # no browser on it
    out = tmp_path / "shot.png"
    assert _view("--screenshot", str(out), str(rrd)) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert err.startswith("auvsim: error: --screenshot: needs headless Chromium")
    assert "AUVSIM_CHROMIUM" in err
    assert not out.exists()
