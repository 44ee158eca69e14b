"""Every command that writes keeps run's promises against every hostile target: the current
directory, `/`, the home directory, a user's folder or file, a symbolic link (live or
dangling), a device, a place that cannot be written, a name the system refuses, another
command's output, a path inside another command's output, and a full disk. Each is one line
on stderr naming the option and the path, exit 2, and nothing of the user's touched; a
command's own previous output is replaced, and nothing else around it changes.

The commands and their targets: `run --out`, `run --rrd`, `sweep --out`, `tune --out`,
`export-mjcf --out`, `plot --out`, `check --json` (the writers of sim/outputs/, by way of
sim/outputs/atomic.py's one set of rules)."""

from __future__ import annotations

import contextlib
import io
import os
import shutil
import subprocess
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pytest

from sim.cli import main
from sim.errors import shown_path
from tests.conftest import SCENARIOS

# A two-second tank test with one statement (tune needs one to maximise).
SHORT = f"""
extends = "{SCENARIOS / "tank_test.toml"}"
name = "short"
commands = [{{ t_s = 0.0, speed_mps = 1.0, depth_m = 0.5, heading_deg = 60.0 }}]
[checks]
surface_m = -0.2
surface_from_s = 1.0
[run]
duration_s = 2.0
[[paper_checks]]
id = "speed_at_2s"
statement = "speed within 5 m/s of 1 m/s at 2 s"
kind = "error_at"
signal = "speed"
t_s = 2.0
limit = 5.0
"""
SWEEP = """
schema = "auvsim.sweep/1"
name = "mc"
base = "short.toml"
[sampling]
method = "lhs"
n = 2
seed = 3
[pmm]
dist = "uniform"
spread = 0.1
mode = "relative"
"""


@dataclass(frozen=True)
class Writer:
    """A command that writes: what its target is (a directory or a file with a suffix), the
    option that names it, and its arguments for a target in a workspace."""

    kind: str
    suffix: str
    option: str
    args: Callable[[Path, str], list[str]]


WRITERS = {
    "run --out": Writer(
        "dir", "", "--out", lambda ws, t: ["run", f"{ws}/short.toml", "--out", t, "--no-rrd"]
    ),
    "run --rrd": Writer(
        "file",
        ".rrd",
        "--rrd",
        lambda ws, t: ["run", f"{ws}/short.toml", "--out", f"{ws}/fresh_run", "--rrd", t],
    ),
    "sweep --out": Writer(
        "dir", "", "--out", lambda ws, t: ["sweep", f"{ws}/mc.toml", "--out", t, "--workers", "1"]
    ),
    "tune --out": Writer(
        "dir",
        "",
        "--out",
        lambda ws, t: [
            *("tune", f"{ws}/short.toml", "--out", t, "--weights", "R.uT"),
            *("--budget", "5", "--population", "5", "--workers", "1"),
        ],
    ),
    "export-mjcf --out": Writer(
        "file", ".xml", "--out", lambda ws, t: ["export-mjcf", f"{ws}/short.toml", "--out", t]
    ),
    "plot --out": Writer("dir", "", "--out", lambda ws, t: ["plot", f"{ws}/run0", "--out", t]),
    "check --json": Writer(
        "file", ".json", "--json", lambda ws, t: ["check", f"{ws}/short.toml", "--json", t]
    ),
}

# Outputs of each command, made once, copied into every workspace.
OUTPUTS = {"run0": "run --out", "sw0": "sweep --out", "tu0": "tune --out", "fig0": "plot --out"}


def _call(args: list[str]) -> tuple[int, str, str]:
    err, out = io.StringIO(), io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
        try:
            code = main(args)
        except SystemExit as exc:  # argparse's own usage errors
            code = exc.code
    return code, out.getvalue(), err.getvalue()


def _listing(root: Path) -> dict[str, object]:
    """Every entry under `root`, hidden ones too: a link's target, a file's bytes, a folder."""
    listing: dict[str, object] = {}
    for p in sorted(root.rglob("*")):
        key = str(p.relative_to(root))
        if p.is_symlink():
            listing[key] = ("link", os.readlink(p))
        elif p.is_file():
            listing[key] = p.read_bytes()
        else:
            listing[key] = "folder"
    return listing


@pytest.fixture(scope="module")
def base(tmp_path_factory) -> Path:
    """The inputs and one output of each directory-writing command."""
    folder = tmp_path_factory.mktemp("hostile")
    (folder / "short.toml").write_text(SHORT, encoding="utf-8")
    (folder / "mc.toml").write_text(SWEEP, encoding="utf-8")
    for name, writer in OUTPUTS.items():
        code, _, err = _call(WRITERS[writer].args(folder, str(folder / name)))
        assert code == 0, err
    return folder


@pytest.fixture
def home(tmp_path_factory, monkeypatch) -> Path:
    """The home directory, apart from the workspace: not inside it, and under none of its
    parents that a case names, so that the rule protecting the current directory and its
    parents and the one protecting the home directory are each tested alone."""
    folder = tmp_path_factory.mktemp("elsewhere") / "home"
    folder.mkdir()
    (folder / ".profile").write_text("the user's profile", encoding="utf-8")
    monkeypatch.setenv("HOME", str(folder))
    return folder


@pytest.fixture
def workspace(base, tmp_path, monkeypatch, home) -> Path:
    """A copy of `base` with a user's things beside it: the current directory."""
    ws = tmp_path / "ws"
    shutil.copytree(base, ws, symlinks=True)
    (ws / "mine").mkdir()
    (ws / "mine" / "notes.txt").write_text("the user's notes", encoding="utf-8")
    monkeypatch.chdir(ws)
    return ws


def _hostile(ws: Path, writer: Writer, case: str) -> str:
    """The target of one case, with what it needs made in the workspace."""
    s = writer.suffix
    if case == "current directory":
        return "."
    if case == "parent directory":
        return ".."
    if case == "root":
        return "/"
    if case == "home":
        return os.environ["HOME"]
    if case == "user folder":
        folder = ws / f"mine{s}" if s else ws / "mine"
        folder.mkdir(exist_ok=True)
        (folder / "keep.txt").write_text("the user's", encoding="utf-8")
        return str(folder)
    if case == "user file":
        (ws / f"notes{s}").write_text("the user's file", encoding="utf-8")
        return str(ws / f"notes{s}")
    if case == "symlink":
        (ws / f"link{s}").symlink_to(ws / "mine")
        return str(ws / f"link{s}")
    if case == "dangling symlink":
        (ws / f"dangling{s}").symlink_to(ws / "nowhere" / "x")
        return str(ws / f"dangling{s}")
    if case == "device":
        return "/dev/full"
    if case == "under a device":
        return f"/dev/null/out{s}"
    if case == "cannot be written":
        return f"/proc/auvsim-test/out{s}"  # not even root may create entries in /proc
    if case == "name too long":
        return str(ws / ("n" * 300 + s))
    if case == "inside a run":
        return str(ws / "run0" / f"x{s}")
    if case == "inside a sweep":
        return str(ws / "sw0" / f"x{s}")
    if case == "inside a tune":
        return str(ws / "tu0" / f"x{s}")
    if case == "inside figures":
        return str(ws / "fig0" / f"x{s}")
    if case in OUTPUTS:
        return str(ws / case)
    raise ValueError(case)


CASES = [
    "current directory",
    "parent directory",
    "root",
    "home",
    "user folder",
    "user file",
    "symlink",
    "dangling symlink",
    "device",
    "under a device",
    "cannot be written",
    "name too long",
    "inside a run",
    "inside a sweep",
    "inside a tune",
    "inside figures",
    *OUTPUTS,
]


def _matrix():
    for name in WRITERS:
        for case in CASES:
            if OUTPUTS.get(case) == name:
                continue  # its own output: replaced (test_own_previous_output_is_replaced)
            yield pytest.param(name, case, id=f"{name}-{case}")


# Why a directory writer refuses the places that are never replaced (whatever they hold).
PROTECTED = {
    "current directory": "is the current directory or one of its parents",
    "parent directory": "is the current directory or one of its parents",
    "home": "is the home directory or one of its parents",
    "root": "is the current directory or one of its parents",
}


@pytest.mark.parametrize(("name", "case"), list(_matrix()))
def test_a_hostile_target_is_one_line_exit_2_and_touches_nothing(workspace, home, name, case):
    writer = WRITERS[name]
    target = _hostile(workspace, writer, case)
    before = _listing(workspace), _listing(home)
    code, out, err = _call(writer.args(workspace, target))
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    shown = shown_path(target) if len(target) < 100 else Path(target).name[:50]
    assert writer.option in lines[0] and shown in lines[0], lines[0]
    if writer.kind == "dir" and case in PROTECTED:
        assert f"{writer.option}: {PROTECTED[case]}: it is never replaced" in lines[0]
    assert out == ""  # refused before any work: no report, no progress
    assert (_listing(workspace), _listing(home)) == before


@pytest.mark.parametrize("name", list(WRITERS))
def test_own_previous_output_is_replaced_and_nothing_else_changes(workspace, name):
    writer = WRITERS[name]
    target = str(workspace / f"own{writer.suffix}")
    assert _call(writer.args(workspace, target))[0] == 0
    first = _listing(workspace)
    code, _, err = _call(writer.args(workspace, target))
    assert code == 0, err
    after = _listing(workspace)
    # The same inputs give the same bytes; nothing beside the target moved.
    outside = {k: v for k, v in after.items() if not k.startswith(f"own{writer.suffix}")}
    assert outside == {k: v for k, v in first.items() if not k.startswith(f"own{writer.suffix}")}
    assert set(after) == set(first)


def _can_mount() -> bool:
    if os.geteuid() != 0 or shutil.which("mount") is None:
        return False
    probe = Path("/tmp") / f"auvsim-mount-probe-{os.getpid()}"
    probe.mkdir(exist_ok=True)
    try:
        ok = subprocess.run(
            ["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(probe)], capture_output=True
        )
        if ok.returncode == 0:
            subprocess.run(["umount", str(probe)], check=True)
        return ok.returncode == 0
    finally:
        probe.rmdir()


@pytest.fixture
def small_disk(tmp_path) -> Path:
    """A 16 MiB tmpfs (root only): room for any one output, then filled."""
    if not _can_mount():
        pytest.skip("mounting a small filesystem needs root and mount(8)")
    mount = tmp_path / "disk"
    mount.mkdir()
    subprocess.run(["mount", "-t", "tmpfs", "-o", "size=16m", "tmpfs", str(mount)], check=True)
    yield mount
    subprocess.run(["umount", "-l", str(mount)], check=True)


def _fill(disk: Path) -> None:
    """Fill `disk` to its last block with a user's files (unbuffered: the error comes at the
    write, not at the close)."""
    for name, block in (("filler", 65536), ("filler2", 512)):
        with contextlib.suppress(OSError), (disk / name).open("wb", buffering=0) as f:
            while True:
                f.write(b"\0" * block)


@pytest.mark.parametrize("name", list(WRITERS))
def test_a_full_disk_is_one_line_exit_2_and_the_previous_output_stays(workspace, small_disk, name):
    writer = WRITERS[name]
    target = str(small_disk / f"own{writer.suffix}")
    assert _call(writer.args(workspace, target))[0] == 0
    _fill(small_disk)
    before, around = _listing(small_disk), _listing(workspace)
    code, _, err = _call(writer.args(workspace, target))
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1, err
    assert "No space left on device" in lines[0] and Path(target).name in lines[0], lines[0]
    assert _listing(small_disk) == before  # the previous output whole, no temporary left
    assert _listing(workspace) == around


def test_a_full_disk_under_the_recording_is_one_line_from_a_process_too(workspace, small_disk):
    """Rerun's native writer logs to the process's own stderr, past Python's: the CLI quiets
    it (RUST_LOG) so that the one line is all the user reads."""
    import sys

    writer = WRITERS["run --rrd"]
    target = str(small_disk / "own.rrd")
    assert _call(writer.args(workspace, target))[0] == 0
    _fill(small_disk)
    env = {k: v for k, v in os.environ.items() if k != "RUST_LOG"}
    done = subprocess.run(
        [sys.executable, "-m", "sim.cli", *writer.args(workspace, target)],
        capture_output=True,
        text=True,
        env=env,
        cwd=workspace,
    )
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "--rrd: cannot be written: No space left on device" in lines[0]
