"""The Rerun viewer (sim/outputs/viewer.py): its command lines bound to 127.0.0.1, the web
viewer served without opening a browser, free ports, the binary, and no display."""

from __future__ import annotations

import os
import socket
import sys

import pytest

from sim.errors import InputError
from sim.outputs import viewer
from sim.outputs.recording import record_run
from sim.outputs.viewer import (
    display_problem,
    free_port,
    port_taken,
    rerun_executable,
    serve_web,
    view,
    viewer_command,
    web_url,
)
from sim.run.runner import run_scenario
from sim.run.scenario import load_scenario
from tests.conftest import SCENARIOS


@pytest.fixture(scope="module")
def rrd(tmp_path_factory):
    result = run_scenario(load_scenario(SCENARIOS / "open_loop_cruise.toml"))
    return record_run(result, tmp_path_factory.mktemp("rrd") / "cruise.rrd")


def test_native_viewer_command_binds_loopback(rrd):
    cmd = viewer_command([rrd, rrd])
    assert cmd == [rerun_executable(), "--bind", "127.0.0.1", str(rrd), str(rrd)]
    assert os.access(cmd[0], os.X_OK)


def test_web_viewer_command_serves_on_loopback_without_a_browser(rrd):
    cmd = viewer_command([rrd], web=True, web_port=9101, grpc_port=9102)
    assert cmd[1:] == [
        "--bind",
        "127.0.0.1",
        "--serve-web",
        "--web-viewer-port",
        "9101",
        "--port",
        "9102",
        str(rrd),
    ]
    assert "--web-viewer" not in cmd  # that one would open a browser here
    assert web_url(9101, 9102) == (
        "http://127.0.0.1:9101/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A9102%2Fproxy"
    )


def test_the_web_viewer_needs_both_ports(rrd):
    with pytest.raises(ValueError, match="`web_port` and `grpc_port` must be set"):
        viewer_command([rrd], web=True, web_port=9101)


def test_a_free_port_is_one_that_can_be_bound_on_loopback():
    port = free_port()
    assert 0 < port < 65536
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", port))  # free indeed


def test_a_port_whose_last_connection_is_closing_is_not_taken():
    """A server (SO_REUSEADDR, as the viewer's servers bind) that closed its side of a
    connection first leaves its port in TIME_WAIT: free to bind again, so not taken; while
    it listens the port is taken."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as server:
        server.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        server.bind(("127.0.0.1", 0))
        server.listen()
        port = server.getsockname()[1]
        assert port_taken(port)
        with socket.create_connection(("127.0.0.1", port)) as client:
            accepted, _ = server.accept()
            accepted.close()  # the server's side closes first: its end waits in TIME_WAIT
            assert client.recv(1) == b""  # its FIN has arrived
    assert not port_taken(port)


def test_the_viewer_binary_can_be_named_by_the_environment(monkeypatch, tmp_path):
    monkeypatch.setenv("RERUN_CLI_PATH", str(tmp_path / "my-rerun"))
    assert rerun_executable() == str(tmp_path / "my-rerun")
    assert viewer_command([tmp_path / "a.rrd"])[0] == str(tmp_path / "my-rerun")


def test_without_a_display_the_native_viewer_points_to_the_web_one(monkeypatch, rrd):
    monkeypatch.setattr(sys, "platform", "linux")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert display_problem() == "no display here ($DISPLAY and $WAYLAND_DISPLAY are unset)"
    with pytest.raises(InputError, match=rf"view: no display here .* auvsim view --web {rrd}"):
        view([rrd])
    monkeypatch.setenv("WAYLAND_DISPLAY", "wayland-0")
    assert display_problem() is None
    with pytest.raises(InputError, match=r"FILE: give at least one \.rrd file"):
        view([])


class _Stopped:
    """A viewer process that has exited at start."""

    returncode = 1

    def poll(self) -> int:
        return self.returncode


def test_a_port_taken_while_the_viewer_starts_is_blamed_on_its_option(monkeypatch, rrd):
    """Both ports free at the check; the gRPC one is taken before the server binds it, and
    the server stops: the error names --grpc-port and the port. Nothing taken: --web."""
    held = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    web_port, grpc_port = free_port(), free_port()

    def start(cmd, **kwargs):
        held.bind(("127.0.0.1", grpc_port))
        held.listen()
        return _Stopped()

    monkeypatch.setattr(viewer, "_popen", start)
    with held, pytest.raises(InputError) as err:
        serve_web([rrd], web_port=web_port, grpc_port=grpc_port)
    assert str(err.value) == (
        f"--grpc-port: port {grpc_port} on 127.0.0.1 is in use: the viewer stopped at start "
        "(exit code 1)"
    )
    assert not port_taken(grpc_port) and not port_taken(web_port)
    monkeypatch.setattr(viewer, "_popen", lambda cmd, **kwargs: _Stopped())
    with pytest.raises(InputError) as err:
        serve_web([rrd], web_port=web_port, grpc_port=grpc_port)
    assert str(err.value) == "--web: the viewer stopped at start (exit code 1)"
