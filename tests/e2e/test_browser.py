"""The web viewer in a real browser: `auvsim view --screenshot` on the tank-test recording,
which serves it on 127.0.0.1 and loads it in headless Chromium (Debian's `chromium`) driven
over the DevTools protocol (sim/outputs/screenshot.py), and writes one PNG once the viewer
shows the recording. The PNG must be the loaded viewer, not its loading screen.

Marker `browser`: deselected by the default `pytest` run; `.ci/run` installs Chromium when it
is missing and runs it on every landing (with AUVSIM_REQUIRE_CHROMIUM=1, so that a missing
browser fails instead of skipping). By hand:

    apt-get install -y chromium
    python -m pytest -m browser -q tests/e2e/test_browser.py

and set AUVSIM_SCREENSHOT=path.png to keep the screenshot. The browser is the one the command
finds ($AUVSIM_CHROMIUM, else `chromium` on PATH).

Whatever it inherits, the command gets the default disposition of SIGINT, and it runs in its
own process group, which is killed at the end whatever happened: no `rerun` server is left
running (Chromium's own group is killed by the command).
"""

from __future__ import annotations

import io
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from matplotlib.image import imread

from sim.cli import main
from sim.outputs.recording import RRD_NAME
from sim.outputs.screenshot import LOADING_RGB, find_chromium
from tests.conftest import ROOT, SCENARIOS
from tests.rerun_env import viewer_env

pytestmark = pytest.mark.browser


CHROMIUM = find_chromium()


REQUIRE_CHROMIUM = os.environ.get("AUVSIM_REQUIRE_CHROMIUM") == "1"


WINDOW = (1600, 1000)


# The whole command: the viewer's app starts in software WebGL, then the recording streams in.
COMMAND_TIMEOUT_S = 400.0


# The recording's colours (sim/outputs/recording/layout.py): the measured signals of the time
# series, and the saturated propellers (markers in the propeller plot, red arrows in the 3-D
# view).
SIGNAL_RGB = (31, 119, 180)


SATURATED_RGB = (230, 30, 30)


# How near a colour must be to count as it (per channel, of 255).
TOLERANCE = 30


def _pixels_near(rgb: np.ndarray, color: tuple[int, int, int], tol: int = TOLERANCE) -> int:
    return int((np.abs(rgb - np.array(color)).max(axis=-1) < tol).sum())


def _rgb(png: bytes) -> np.ndarray:
    return (imread(io.BytesIO(png))[..., :3] * 255).round().astype(int)


def _content(rgb: np.ndarray) -> dict[str, float]:
    flat = rgb.reshape(-1, 3)
    h, w = rgb.shape[:2]
    centre = rgb[h // 4 : 3 * h // 4, w // 4 : 3 * w // 4]
    return {
        "colours": len(np.unique(flat[:, 0] * 65536 + flat[:, 1] * 256 + flat[:, 2])),
        "signal": _pixels_near(rgb, SIGNAL_RGB),
        "saturated": _pixels_near(rgb, SATURATED_RGB),
        # The share of the centre half that has the loading screen's colour (1 on it: its
        # text is outside the colour's tolerance only on a few hundred pixels).
        "centre_loading": _pixels_near(centre, LOADING_RGB) / (centre.shape[0] * centre.shape[1]),
    }


def test_content_tells_the_loading_screen_from_a_drawn_one():
    """The measures on two made-up pictures: the loading screen's colour everywhere but a
    line of text, and a picture with the recording's signal and saturation colours."""
    loading = np.tile(np.array(LOADING_RGB), (WINDOW[1], WINDOW[0], 1))
    loading[500:520, 700:900] = (202, 216, 222)  # its text colour (#cad8de)
    c = _content(loading)
    # The centre half is 800 x 500 pixels, the text 200 x 20 of them.
    assert c["centre_loading"] == pytest.approx(1 - 200 * 20 / (800 * 500))
    assert c["colours"] == 2 and c["signal"] == 0
    drawn = np.full_like(loading, 250)
    drawn[100:200, 100:200] = SIGNAL_RGB
    drawn[300:310, 100:200] = SATURATED_RGB
    c = _content(drawn)
    assert c["centre_loading"] == 0.0
    assert c["signal"] == 100 * 100 and c["saturated"] == 10 * 100


@pytest.mark.skipif(
    CHROMIUM is None and not REQUIRE_CHROMIUM,
    reason="needs Debian's chromium (apt-get install chromium)",
)
def test_a_screenshot_of_the_web_viewer_shows_the_tank_test(tmp_path):
    assert CHROMIUM is not None, "AUVSIM_REQUIRE_CHROMIUM=1 but no chromium on PATH"
    run = tmp_path / "tank_test"
    assert main(["run", str(SCENARIOS / "tank_test.toml"), "--out", str(run)]) == 0
    out = tmp_path / "viewer.png"
    log = (tmp_path / "viewer.log").open("w")
    size = f"{WINDOW[0]}x{WINDOW[1]}"
    cmd = [sys.executable, "-m", "sim.cli", "view", "--screenshot", str(out), "--size", size]
    proc = subprocess.Popen(
        [*cmd, "--wait", "2", str(run / RRD_NAME)],
        stdout=subprocess.PIPE,
        stderr=log,
        text=True,
        env=viewer_env(tmp_path),
        cwd=ROOT,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
        start_new_session=True,  # the rerun server it starts is in its group
    )
    try:
        stdout, _ = proc.communicate(timeout=COMMAND_TIMEOUT_S)
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)  # whatever is left of the group
        except ProcessLookupError:
            pass
        proc.wait()
        log.close()
    assert proc.returncode == 0, (tmp_path / "viewer.log").read_text()[-2000:]
    assert stdout.strip() == f"screenshot: {out}"
    png = out.read_bytes()
    if os.environ.get("AUVSIM_SCREENSHOT"):
        shutil.copyfile(out, Path(os.environ["AUVSIM_SCREENSHOT"]))
    assert png.startswith(b"\x89PNG\r\n\x1a\n")
    rgb = _rgb(png)
    assert rgb.shape[:2] == (WINDOW[1], WINDOW[0])
    content = _content(rgb)
    # The centre is not the loading screen, and the recording's plots and markers are drawn
    # (not the viewer's welcome screen either).
    assert content["centre_loading"] < 0.05, content
    assert content["colours"] > 2000, content
    assert content["signal"] > 300 and content["saturated"] > 100, content
