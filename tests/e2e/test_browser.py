"""The web viewer in a real browser: `auvsim view --web` on the tank-test recording, loaded in
headless Chromium (Debian's `chromium`) driven over the DevTools protocol, with a screenshot
once the viewer has rendered.

Marker `browser`: deselected by the default `pytest` run; `.ci/run` installs Chromium when it
is missing and runs it on every landing (with AUVSIM_REQUIRE_CHROMIUM=1, so that a missing
browser fails instead of skipping). By hand:

    apt-get install -y chromium
    python -m pytest -m browser -q tests/e2e/test_browser.py

and set AUVSIM_SCREENSHOT=path.png to keep the screenshot. Chromium gets no network but
loopback: host names other than 127.0.0.1 do not resolve and every other address goes to a
dead local proxy (the viewer page asks for web fonts and examples, which then fail fast).

Whatever it inherits, the viewer gets the default disposition of SIGINT (a parent that ignores
SIGINT, as a shell does for background jobs, would otherwise make the test's Ctrl-C a no-op),
and each process the test starts runs in its own process group, which is killed at the end
whatever happened: no `rerun` server or Chromium is left running.
"""

from __future__ import annotations

import base64
import io
import json
import os
import select
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from matplotlib.image import imread

from sim.cli import main
from sim.outputs.recording import RRD_NAME
from tests.conftest import ROOT, SCENARIOS
from tests.rerun_env import URL, read_line, viewer_env

pytestmark = pytest.mark.browser


CHROMIUM = os.environ.get("AUVSIM_CHROMIUM") or shutil.which("chromium")


REQUIRE_CHROMIUM = os.environ.get("AUVSIM_REQUIRE_CHROMIUM") == "1"


WINDOW = (1600, 1000)


RENDER_TIMEOUT_S = 120.0


# The recording's colours (sim/outputs/recording/layout.py): the measured signals of the time
# series, and the saturated propellers (markers in the propeller plot, red arrows in the 3-D
# view).
SIGNAL_RGB = (31, 119, 180)


SATURATED_RGB = (230, 30, 30)


class DevTools:
    """Chromium over --remote-debugging-pipe: NUL-terminated JSON on fds 3 (in) and 4 (out),
    so no websocket library is needed."""

    def __init__(self, exe: str, profile: Path) -> None:
        to_chrome_r, self._to_chrome = os.pipe()
        self._from_chrome, from_chrome_w = os.pipe()
        args = [
            exe,
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-background-networking",
            f"--user-data-dir={profile}",
            "--remote-debugging-pipe",
            f"--window-size={WINDOW[0]},{WINDOW[1]}",
            # WebGL without a GPU: SwiftShader, which recent Chromium gates behind this flag.
            "--use-angle=swiftshader",
            "--enable-unsafe-swiftshader",
            # Loopback only.
            "--host-resolver-rules=MAP * ~NOTFOUND, EXCLUDE 127.0.0.1",
            "--proxy-server=http://127.0.0.1:9",
            "--proxy-bypass-list=127.0.0.1",
            "--no-first-run",
            "--no-default-browser-check",
            "--disable-sync",
            "--disable-extensions",
            "--disable-component-update",
            "--disable-default-apps",
            "--mute-audio",
            "about:blank",
        ]

        def pipes_to_3_and_4() -> None:
            # Move both ends above 4 first, so that neither dup2 clobbers the other.
            a, b = os.dup(to_chrome_r), os.dup(from_chrome_w)
            while a <= 4:
                a = os.dup(a)
            while b <= 4:
                b = os.dup(b)
            os.dup2(a, 3)
            os.dup2(b, 4)

        self._log = (profile / "chromium.log").open("w")
        self.proc = subprocess.Popen(
            args,
            stdin=subprocess.DEVNULL,
            stdout=self._log,
            stderr=self._log,
            close_fds=False,
            preexec_fn=pipes_to_3_and_4,
            start_new_session=True,  # its renderer and GPU processes go with it
        )
        os.close(to_chrome_r)
        os.close(from_chrome_w)
        self._buffer = b""
        self._next_id = 0
        self.session: str | None = None

    def call(self, method: str, params: dict | None = None, *, timeout_s: float = 30.0) -> dict:
        self._next_id += 1
        msg: dict = {"id": self._next_id, "method": method, "params": params or {}}
        if self.session is not None and not method.startswith(("Target.", "Browser.")):
            msg["sessionId"] = self.session
        os.write(self._to_chrome, json.dumps(msg).encode() + b"\0")
        deadline = time.monotonic() + timeout_s
        while True:
            while b"\0" in self._buffer:
                raw, self._buffer = self._buffer.split(b"\0", 1)
                reply = json.loads(raw)
                if reply.get("id") == self._next_id:
                    if "error" in reply:
                        raise RuntimeError(f"{method}: {reply['error']}")
                    return reply.get("result", {})
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError(f"DevTools {method} did not answer in {timeout_s} s")
            ready, _, _ = select.select([self._from_chrome], [], [], left)
            if ready:
                chunk = os.read(self._from_chrome, 1 << 20)
                if not chunk:
                    raise RuntimeError("Chromium closed the DevTools pipe")
                self._buffer += chunk

    def open(self, url: str) -> None:
        target = self.call("Target.createTarget", {"url": "about:blank"})["targetId"]
        self.session = self.call("Target.attachToTarget", {"targetId": target, "flatten": True})[
            "sessionId"
        ]
        self.call("Page.enable")
        self.call(
            "Emulation.setDeviceMetricsOverride",
            {"width": WINDOW[0], "height": WINDOW[1], "deviceScaleFactor": 1, "mobile": False},
        )
        self.call("Page.navigate", {"url": url})

    def evaluate(self, expression: str):
        result = self.call("Runtime.evaluate", {"expression": expression, "returnByValue": True})
        return result["result"].get("value")

    def screenshot(self) -> bytes:
        return base64.b64decode(self.call("Page.captureScreenshot", {"format": "png"})["data"])

    def close(self) -> None:
        try:
            self.call("Browser.close", timeout_s=5.0)
        except (RuntimeError, TimeoutError, OSError):
            pass
        try:
            self.proc.wait(10)
        except subprocess.TimeoutExpired:
            pass
        kill_group(self.proc)
        os.close(self._to_chrome)
        os.close(self._from_chrome)
        self._log.close()


# The loading page's elements (the viewer's index.html): the canvas shows once the Wasm app
# runs, and the centred text ("Loading ...", or an error) hides.
_DOM_STATE = (
    "[document.getElementById('the_canvas_id').classList.contains('visible'),"
    " document.getElementById('center_text').classList.contains('hidden')]"
)


def reset_sigint() -> None:
    """In the child: SIGINT's default disposition, whatever the parent ignores."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def kill_group(proc: subprocess.Popen) -> None:
    """Kill `proc`'s process group (it leads one: start_new_session) and reap `proc`."""
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass
    proc.wait()


def _pixels_near(rgb: np.ndarray, color: tuple[int, int, int], tol: int = 30) -> int:
    return int((np.abs(rgb - np.array(color)).max(axis=-1) < tol).sum())


def _content(png: bytes) -> dict[str, int]:
    rgb = (imread(io.BytesIO(png))[..., :3] * 255).round().astype(int)
    flat = rgb.reshape(-1, 3)
    return {
        "colours": len(np.unique(flat[:, 0] * 65536 + flat[:, 1] * 256 + flat[:, 2])),
        "signal": _pixels_near(rgb, SIGNAL_RGB),
        "saturated": _pixels_near(rgb, SATURATED_RGB),
    }


def _rendered(content: dict[str, int]) -> bool:
    """Not the loading (or welcome) screen: the recording's plots and markers are drawn."""
    return content["colours"] > 2000 and content["signal"] > 300 and content["saturated"] > 100


@pytest.mark.skipif(
    CHROMIUM is None and not REQUIRE_CHROMIUM,
    reason="needs Debian's chromium (apt-get install chromium)",
)
def test_web_viewer_renders_the_tank_test_in_chromium(tmp_path):
    assert CHROMIUM is not None, "AUVSIM_REQUIRE_CHROMIUM=1 but no chromium on PATH"
    run = tmp_path / "tank_test"
    assert main(["run", str(SCENARIOS / "tank_test.toml"), "--out", str(run)]) == 0
    env = viewer_env(tmp_path)
    server_log = (tmp_path / "viewer.log").open("w")
    server = subprocess.Popen(
        [sys.executable, "-m", "sim.cli", "view", "--web", str(run / RRD_NAME)],
        stdout=subprocess.PIPE,
        stderr=server_log,
        text=True,
        env=env,
        cwd=ROOT,
        preexec_fn=reset_sigint,
        start_new_session=True,  # the rerun server it starts is in its group
    )
    profile = tmp_path / "chromium-profile"
    profile.mkdir()
    browser = None
    try:
        match = URL.search(read_line(server, timeout_s=60.0))
        assert match, (tmp_path / "viewer.log").read_text()[-2000:]
        browser = DevTools(CHROMIUM, profile)
        browser.open(match[0])
        deadline = time.monotonic() + RENDER_TIMEOUT_S
        state, content, png = None, {}, b""
        while time.monotonic() < deadline:
            time.sleep(1.0)
            state = browser.evaluate(_DOM_STATE)
            png = browser.screenshot()
            content = _content(png)
            if state == [True, True] and _rendered(content):
                break
        # Let the data that is still streaming in settle, then take the screenshot to keep.
        time.sleep(2.0)
        png = browser.screenshot()
        content = _content(png)
        state = browser.evaluate(_DOM_STATE)
    finally:
        if browser is not None:
            browser.close()
        server.send_signal(signal.SIGINT)  # what Ctrl-C sends: the viewer stops its server
        try:
            server.wait(30)
        except subprocess.TimeoutExpired:
            pass
        code = server.returncode
        kill_group(server)  # whatever is left of the group: a stuck server, its rerun child
        server_log.close()
    (tmp_path / "viewer.png").write_bytes(png)
    if os.environ.get("AUVSIM_SCREENSHOT"):
        Path(os.environ["AUVSIM_SCREENSHOT"]).write_bytes(png)
    assert imread(io.BytesIO(png)).shape[:2] == (WINDOW[1], WINDOW[0])
    assert state == [True, True], "the viewer page still shows its loading text"
    assert _rendered(content), f"the screenshot looks like the loading screen: {content}"
    assert code == 0
