"""A picture of the web viewer: the recordings served on 127.0.0.1 (`sim.outputs.viewer`),
loaded in headless Chromium driven over the DevTools protocol, and one PNG of the page once
the viewer has replaced its loading screen.

`chromium --headless --screenshot URL` cannot do this: it captures the page as soon as it has
loaded, which for the Rerun viewer is its "Loading Application Bundle..." screen (the app is
WebAssembly that starts afterwards). Here the page is watched until the viewer's canvas shows
and the loading text hides, then given `wait_s` more for the data to stream in and render.

Chromium runs in its own process group with a private profile, WebGL through SwiftShader (no
GPU needed), and no network but loopback: host names other than 127.0.0.1 do not resolve and
every other address goes to a dead local proxy (the viewer page asks for web fonts and
examples, which then fail fast). The group is killed at the end, whatever happened.
"""

from __future__ import annotations

import base64
import json
import os
import select
import shutil
import signal
import subprocess
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from sim.errors import InputError
from sim.outputs.atomic import atomic_target, check_target
from sim.outputs.viewer import web_server

# The browser: $AUVSIM_CHROMIUM, else the first of these names on PATH (Debian's package is
# `chromium`; other systems name it otherwise).
CHROMIUM_ENV = "AUVSIM_CHROMIUM"
CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
OPTION = "--screenshot"

# Decisions: the page's size in CSS pixels (the viewer's default layout is legible at it);
# how long the data may stream in after the viewer shows; how long the viewer may take to
# show the recording (WebGL in software on two busy cores: 54 s).
DEFAULT_SIZE = (1600, 1000)
DEFAULT_WAIT_S = 5.0
LOAD_TIMEOUT_S = 240.0
_DEVTOOLS_TIMEOUT_S = 30.0
_CLOSE_TIMEOUT_S = 5.0
_POLL_S = 0.5

# The loading screen's background (the body of the viewer's index.html, #0d1011): what the
# page shows wherever the viewer has not drawn.
LOADING_RGB = (0x0D, 0x10, 0x11)

# The loading page's elements (the viewer's index.html): the canvas shows once the Wasm app
# runs, and the centred text ("Loading ...", or an error) hides.
_VIEWER_SHOWN = (
    "[document.getElementById('the_canvas_id').classList.contains('visible'),"
    " document.getElementById('center_text').classList.contains('hidden')]"
)
_PAGE_TEXT = "(document.getElementById('center_text') || {}).innerText || ''"
# Once the app runs it shows its welcome screen until the first recording has arrived (tens
# of seconds later in software rendering). The app's handle (`window._handle`, set by the
# index.html) serializes the viewer's state, which names the recording it shows as
# `about:recording?app_id=...`: true once it does, false before, null where this viewer has
# no such handle (then the viewer showing is all that can be waited for).
_RECORDING_SHOWN = (
    "(() => { try { const s = window._handle.viewer_state();"
    " return new TextDecoder('latin1').decode(s).includes('about:recording'); }"
    " catch (e) { return null; } })()"
)

_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def find_chromium() -> str | None:
    """The Chromium to drive: $AUVSIM_CHROMIUM, else the first Chromium on PATH, or None."""
    override = os.environ.get(CHROMIUM_ENV)
    if override:
        return override
    for name in CHROMIUM_NAMES:
        found = shutil.which(name)
        if found:
            return found
    return None


def chromium_executable(option: str = OPTION) -> str:
    """`find_chromium()`, or `InputError` naming `option` when there is none."""
    exe = find_chromium()
    if exe is None:
        raise InputError(
            None,
            option,
            "needs headless Chromium, which is not installed here: install it "
            f"(Debian: apt-get install chromium) or set ${CHROMIUM_ENV} to its path",
        )
    return exe


def kill_group(proc: subprocess.Popen) -> None:
    """Kill `proc`'s process group (it leads one: start_new_session) and reap `proc`."""
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass
    proc.wait()


class DevTools:
    """Headless Chromium over --remote-debugging-pipe: NUL-terminated JSON on fds 3 (in) and
    4 (out), so no websocket library is needed. One page of `size` (width, height)."""

    def __init__(self, exe: str, profile: Path, size: tuple[int, int] = DEFAULT_SIZE) -> None:
        self.size = size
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
            f"--window-size={size[0]},{size[1]}",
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

        def child() -> None:
            # Move both ends above 4 first, so that neither dup2 clobbers the other.
            a, b = os.dup(to_chrome_r), os.dup(from_chrome_w)
            while a <= 4:
                a = os.dup(a)
            while b <= 4:
                b = os.dup(b)
            os.dup2(a, 3)
            os.dup2(b, 4)
            signal.signal(signal.SIGINT, signal.SIG_DFL)

        self._log = (profile / "chromium.log").open("w")
        try:
            self.proc = subprocess.Popen(
                args,
                stdin=subprocess.DEVNULL,
                stdout=self._log,
                stderr=self._log,
                close_fds=False,
                preexec_fn=child,
                start_new_session=True,  # its renderer and GPU processes go with it
            )
        except OSError as exc:
            for fd in (to_chrome_r, from_chrome_w, self._to_chrome, self._from_chrome):
                os.close(fd)
            self._log.close()
            raise InputError(None, OPTION, f"Chromium ({exe}) does not start: {exc}") from None
        os.close(to_chrome_r)
        os.close(from_chrome_w)
        self._buffer = b""
        self._next_id = 0
        self.session: str | None = None

    def __enter__(self) -> DevTools:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def call(
        self, method: str, params: dict | None = None, *, timeout_s: float = _DEVTOOLS_TIMEOUT_S
    ) -> dict:
        """One DevTools command; its result, `RuntimeError` for an error or a closed pipe,
        `TimeoutError` when no answer comes."""
        self._next_id += 1
        msg: dict = {"id": self._next_id, "method": method, "params": params or {}}
        if self.session is not None and not method.startswith(("Target.", "Browser.")):
            msg["sessionId"] = self.session
        try:
            os.write(self._to_chrome, json.dumps(msg).encode() + b"\0")
        except BrokenPipeError:
            # A browser that has already exited: the same failure as its pipe closing while
            # we wait for an answer (which of the two we see is a race).
            raise RuntimeError("Chromium closed the DevTools pipe") from None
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
        """A new page of `size` showing `url`."""
        target = self.call("Target.createTarget", {"url": "about:blank"})["targetId"]
        self.session = self.call("Target.attachToTarget", {"targetId": target, "flatten": True})[
            "sessionId"
        ]
        self.call("Page.enable")
        width, height = self.size
        self.call(
            "Emulation.setDeviceMetricsOverride",
            {"width": width, "height": height, "deviceScaleFactor": 1, "mobile": False},
        )
        self.call("Page.navigate", {"url": url})

    def evaluate(self, expression: str) -> Any:
        """The value of a JavaScript expression in the page."""
        result = self.call("Runtime.evaluate", {"expression": expression, "returnByValue": True})
        return result["result"].get("value")

    def screenshot(self) -> bytes:
        """The page as PNG bytes."""
        return base64.b64decode(self.call("Page.captureScreenshot", {"format": "png"})["data"])

    def viewer_shown(self) -> bool:
        """Whether the Rerun viewer has replaced its loading screen."""
        return self.evaluate(_VIEWER_SHOWN) == [True, True]

    def recording_shown(self) -> bool | None:
        """Whether the viewer shows a recording (not its welcome screen); None if this
        viewer does not say."""
        return self.evaluate(_RECORDING_SHOWN)

    def close(self) -> None:
        """Close the browser; its whole process group is killed whatever it does."""
        try:
            self.call("Browser.close", timeout_s=_CLOSE_TIMEOUT_S)
        except (RuntimeError, TimeoutError, OSError):
            pass
        try:
            self.proc.wait(_CLOSE_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            pass
        kill_group(self.proc)
        os.close(self._to_chrome)
        os.close(self._from_chrome)
        self._log.close()


def wait_for_viewer(browser: DevTools, timeout_s: float = LOAD_TIMEOUT_S) -> None:
    """Return once the page shows the viewer with a recording in it; `InputError` naming
    --screenshot if it does not within `timeout_s` (with the page's own message, which says
    why: no WebGL, say)."""
    deadline = time.monotonic() + timeout_s
    while not (browser.viewer_shown() and browser.recording_shown() is not False):
        if time.monotonic() > deadline:
            text = " ".join(str(browser.evaluate(_PAGE_TEXT) or "").split())
            shown = f": the page says {text!r}" if text else ""
            why = f"the web viewer did not show the recording in {timeout_s:g} s{shown}"
            raise InputError(None, OPTION, why)
        time.sleep(_POLL_S)


def capture(
    url: str,
    *,
    size: tuple[int, int] = DEFAULT_SIZE,
    wait_s: float = DEFAULT_WAIT_S,
    load_timeout_s: float = LOAD_TIMEOUT_S,
    chromium: str | None = None,
) -> bytes:
    """A PNG of the web viewer at `url`, `wait_s` after it has replaced its loading screen."""
    exe = chromium or chromium_executable()
    with tempfile.TemporaryDirectory(prefix="auvsim-chromium-") as profile:
        with DevTools(exe, Path(profile), size) as browser:
            try:
                browser.open(url)
                wait_for_viewer(browser, load_timeout_s)
                time.sleep(wait_s)
                return browser.screenshot()
            except (RuntimeError, TimeoutError, OSError) as exc:  # the browser failed us
                raise InputError(None, OPTION, f"Chromium ({exe}) failed: {exc}") from None


def is_png(path: Path) -> bool:
    """Whether `path` is a PNG file (a previous screenshot, which may be replaced)."""
    try:
        with path.open("rb") as f:
            return f.read(len(_PNG_SIGNATURE)) == _PNG_SIGNATURE
    except OSError:
        return False


def screenshot(
    files: Sequence[str | Path],
    out: str | Path,
    *,
    size: tuple[int, int] = DEFAULT_SIZE,
    wait_s: float = DEFAULT_WAIT_S,
    web_port: int = 0,
    grpc_port: int = 0,
    load_timeout_s: float = LOAD_TIMEOUT_S,
) -> Path:
    """Write `out`, a PNG of the web viewer showing `files`; the servers and the browser
    are stopped afterwards. An existing `out` is replaced only if it is a PNG."""
    exe = chromium_executable()
    target = {"option": OPTION, "replaceable": is_png, "what": "screenshot"}
    out = check_target(out, **target)
    with web_server(files, web_port=web_port, grpc_port=grpc_port) as (url, _):
        png = capture(url, size=size, wait_s=wait_s, load_timeout_s=load_timeout_s, chromium=exe)
    with atomic_target(out, **target) as tmp:
        tmp.write_bytes(png)
    return out
