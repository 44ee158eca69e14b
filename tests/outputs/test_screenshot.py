"""The web viewer's screenshot (sim/outputs/screenshot.py) without a browser: which Chromium
it drives, the one-line error where there is none or it does not start, which files it may
replace, and that its loading-screen colour is the one the viewer's page paints. The picture
itself is taken in tests/e2e/test_browser.py (marker `browser`)."""

from __future__ import annotations

import re
import urllib.request

import pytest

from sim.errors import InputError
from sim.outputs.recording import record_run
from sim.outputs.screenshot import (
    CHROMIUM_ENV,
    LOADING_RGB,
    DevTools,
    capture,
    chromium_executable,
    find_chromium,
    is_png,
    screenshot,
)
from sim.outputs.viewer import web_server
from sim.run.runner import run_scenario
from sim.run.scenario import load_scenario
from tests.conftest import SCENARIOS
from tests.rerun_env import viewer_env


@pytest.fixture(scope="module")
def rrd(tmp_path_factory):
    result = run_scenario(load_scenario(SCENARIOS / "open_loop_cruise.toml"))
    return record_run(result, tmp_path_factory.mktemp("rrd") / "cruise.rrd")


def _executable(path):
    path.write_text("#!/bin/sh\nexit 0\n")
    path.chmod(0o755)
    return path


def test_chromium_is_the_environment_s_or_the_first_on_path(monkeypatch, tmp_path):
    monkeypatch.setenv(CHROMIUM_ENV, "/opt/my/chrome")
    assert find_chromium() == "/opt/my/chrome"
    monkeypatch.delenv(CHROMIUM_ENV)
    monkeypatch.setenv("PATH", str(tmp_path))
    assert find_chromium() is None
    _executable(tmp_path / "google-chrome")
    assert find_chromium() == str(tmp_path / "google-chrome")
    _executable(tmp_path / "chromium")  # Debian's name comes first
    assert find_chromium() == str(tmp_path / "chromium")


def test_no_chromium_is_one_error_naming_the_option(monkeypatch, tmp_path, rrd):
    monkeypatch.delenv(CHROMIUM_ENV, raising=False)
    monkeypatch.setenv("PATH", str(tmp_path))
    with pytest.raises(InputError) as err:
        chromium_executable()
    text = str(err.value)
    assert text.startswith("--screenshot: needs headless Chromium, which is not installed here")
    assert "\n" not in text and CHROMIUM_ENV in text
    out = tmp_path / "shot.png"
    with pytest.raises(InputError, match="--screenshot: needs headless Chromium"):
        screenshot([rrd], out)
    assert not out.exists()


def test_a_chromium_that_does_not_start_is_an_error_naming_the_option(tmp_path):
    with pytest.raises(InputError, match=r"--screenshot: Chromium \(.*nothing\) does not start"):
        DevTools(str(tmp_path / "nothing"), tmp_path)


def test_only_a_png_is_replaced(tmp_path, rrd, monkeypatch):
    png = tmp_path / "old.png"
    png.write_bytes(b"\x89PNG\r\n\x1a\n" + b"\0" * 16)
    text = tmp_path / "notes.png"
    text.write_text("my notes")
    assert is_png(png) and not is_png(text) and not is_png(tmp_path / "none.png")
    monkeypatch.setenv(CHROMIUM_ENV, str(_executable(tmp_path / "chromium")))
    with pytest.raises(InputError, match="--screenshot: exists and is not a previous screenshot"):
        screenshot([rrd], text)
    assert text.read_text() == "my notes"


def test_the_loading_screen_colour_is_the_viewer_page_s_background(rrd, tmp_path, monkeypatch):
    """LOADING_RGB is what the served index.html paints behind its loading text."""
    for key in ("XDG_CONFIG_HOME", "XDG_DATA_HOME"):  # the server's analytics off
        monkeypatch.setenv(key, viewer_env(tmp_path)[key])
    with web_server([rrd]) as (url, _):
        page = urllib.request.urlopen(url.split("?")[0], timeout=10).read().decode()
    body = re.search(r"body\s*\{\s*background:\s*#([0-9a-fA-F]{6});", page)
    assert body, "the viewer page no longer sets its body's background"
    assert tuple(bytes.fromhex(body[1])) == LOADING_RGB == (13, 16, 17)


def test_a_chromium_that_closes_its_pipe_is_an_error_naming_the_option(tmp_path):
    """A "browser" that exits at once: the DevTools pipe closes, and the error says so in one
    line, with nothing left running."""
    fake = _executable(tmp_path / "chromium")
    with pytest.raises(InputError) as err:
        capture("http://127.0.0.1:9/", chromium=str(fake))
    assert str(err.value) == (
        f"--screenshot: Chromium ({fake}) failed: Chromium closed the DevTools pipe"
    )
