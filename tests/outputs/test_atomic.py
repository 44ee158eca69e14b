"""The atomic writer (sim/outputs/atomic.py): concurrent writers leave one complete set,
files are fsync'd before the rename, SIGTERM cleans up like SIGINT, and a target is checked
naming its option."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import pytest

import sim.outputs.atomic as atomic
from sim.cli import main
from sim.errors import InputError
from sim.outputs.files import write_atomically
from sim.outputs.kinds import SUMMARY_NAME, TRAJECTORY_NAME, is_run_directory
from tests.conftest import ROOT, SCENARIOS

CRUISE = SCENARIOS / "open_loop_cruise.toml"


SHORT = (
    CRUISE.read_text()
    .replace("duration_s = 30.0", "duration_s = 1.0")
    .replace('name = "open_loop_cruise"', 'name = "short"')
)


@pytest.fixture
def short(tmp_path) -> Path:
    path = tmp_path / "short.toml"
    path.write_text(SHORT)
    return path


def test_concurrent_writers_leave_one_complete_set(tmp_path):
    out = tmp_path / "run"
    names = ("trajectory.csv", "summary.json", "recording.rrd")
    start = threading.Barrier(8)
    errors: list[BaseException] = []

    def writer(k: int) -> None:
        def write(path: Path) -> None:
            time.sleep(0.01 * (k % 3))
            path.write_text(f"writer {k}\n" * (1000 * (k + 1)))

        try:
            start.wait()
            for _ in range(5):
                write_atomically(out, dict.fromkeys(names, write))
        except BaseException as exc:
            errors.append(exc)

    threads = [threading.Thread(target=writer, args=(k,)) for k in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == []
    assert sorted(p.name for p in out.iterdir()) == sorted(names)
    contents = {(out / n).read_text() for n in names}
    assert len(contents) == 1  # all three from one writer
    [text] = contents
    k = int(text.split()[1])
    assert text == f"writer {k}\n" * (1000 * (k + 1))
    assert [p.name for p in tmp_path.iterdir()] == ["run"]  # no temporary left


def test_files_are_fsynced_before_the_rename(tmp_path, monkeypatch):
    synced: list[str] = []
    events: list[tuple[str, str]] = []
    real_fsync, real_exchange, real_rename = os.fsync, atomic._exchange, os.rename

    def fsync(fd: int) -> None:
        synced.append(os.readlink(f"/proc/self/fd/{fd}"))
        real_fsync(fd)

    def publish(kind, real):
        def wrapped(a, b, *rest):
            events.append((kind, str(a)))
            # What has been flushed from the temporary directory when it is published.
            events.append(("synced", ",".join(sorted(Path(s).name for s in synced))))
            return real(a, b, *rest)

        return wrapped

    monkeypatch.setattr(os, "fsync", fsync)
    monkeypatch.setattr(atomic, "_exchange", publish("exchange", real_exchange))
    monkeypatch.setattr(os, "rename", publish("rename", real_rename))
    out = tmp_path / "run"
    write_atomically(
        out, {"a.csv": lambda p: p.write_text("a"), "b.json": lambda p: p.write_text("b")}
    )
    kind, _ = events[0]
    assert kind == "rename"  # the first publication: a plain rename
    flushed = events[1][1].split(",")
    assert {"a.csv", "b.json"} <= set(flushed)
    assert any(Path(s).name.startswith(".run.partial-") for s in synced)  # the directory too
    events.clear()
    synced.clear()
    write_atomically(out, {"a.csv": lambda p: p.write_text("c")}, replaceable=lambda p: True)
    assert events[0][0] == "exchange"  # a replacement: one atomic swap
    assert "a.csv" in events[1][1].split(",")
    assert (out / "a.csv").read_text() == "c" and not (out / "b.json").exists()


# --- signals ------------------------------------------------------------------------------------
_BLOCKED_WRITER = textwrap.dedent(
    """
    import sys, time
    from pathlib import Path
    import sim.outputs.files as files
    from sim.cli import main

    def slow(result, path):
        Path(path).write_bytes(b"RRF2 part of a recording")
        print("writing", flush=True)
        time.sleep(120)

    files.write_recording = slow
    sys.exit(main(["run", sys.argv[1], "--out", sys.argv[2]]))
    """
)


@pytest.mark.parametrize(("signum", "code"), [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_a_signal_while_writing_removes_the_temporary_directory(tmp_path, short, signum, code):
    out = tmp_path / "work" / "run"
    proc = subprocess.Popen(
        [sys.executable, "-c", _BLOCKED_WRITER, str(short), str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=ROOT,
        # Whatever the parent ignores, the child gets the default disposition of SIGINT.
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
        start_new_session=True,
    )
    try:
        assert proc.stdout.readline().strip() == "writing"
        partial = [p.name for p in out.parent.iterdir()]
        assert len(partial) == 1 and partial[0].startswith(".run.partial-")
        proc.send_signal(signum)
        assert proc.wait(timeout=60) == code
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    # No temporary left, and not even the folder made for the target.
    assert not out.parent.exists() and list(tmp_path.iterdir()) == [short]
    assert ("terminated" if signum == signal.SIGTERM else "interrupted") in proc.stderr.read()


def test_check_target_from_python_names_the_option(tmp_path):
    (tmp_path / "f").write_text("x")
    with pytest.raises(InputError, match="--out: exists and is not a directory"):
        atomic.check_target(tmp_path / "f", directory=True, option="--out")


def _run_dir_with_a_link(folder: Path, user: Path) -> Path:
    """A would-be run directory: a real trajectory.csv, and summary.json a link to `user`."""
    folder.mkdir()
    (folder / TRAJECTORY_NAME).write_text("t,x\n0,0\n")
    (folder / SUMMARY_NAME).symlink_to(user)
    return folder


def test_a_run_directory_holding_a_symlink_is_not_replaced(tmp_path, short, capsys):
    """A folder that looks like a previous run but holds a link to a user's file: exit 2
    naming --out, before the run; the folder, the link and the user's file as they were."""
    user = tmp_path / "notes.json"
    user.write_text('{"the user": "notes"}')
    out = _run_dir_with_a_link(tmp_path / "run", user)
    assert main(["run", str(short), "--out", str(out), "--no-rrd"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == (
        f"auvsim: error: {out}: --out: exists and is not a previous run directory: only a "
        "previous run directory or an empty directory is replaced; give another path"
    )
    assert sorted(p.name for p in out.iterdir()) == [SUMMARY_NAME, TRAJECTORY_NAME]
    assert os.readlink(out / SUMMARY_NAME) == str(user)
    assert user.read_text() == '{"the user": "notes"}'
    assert (out / TRAJECTORY_NAME).read_text() == "t,x\n0,0\n"


def test_a_symlink_planted_while_writing_stops_the_replacement(tmp_path):
    """The target is checked again before the swap: a previous run that gains a link to a
    user's file while the new one is written is not replaced, and the temporary goes."""
    user = tmp_path / "notes.json"
    user.write_text("the user's")
    out = tmp_path / "run"
    out.mkdir()
    (out / TRAJECTORY_NAME).write_text("old")
    with pytest.raises(InputError, match=r"--out: exists and is not a previous output"):
        with atomic.atomic_target(
            out, directory=True, option="--out", replaceable=is_run_directory
        ) as tmp:
            (tmp / TRAJECTORY_NAME).write_text("new")
            (out / SUMMARY_NAME).symlink_to(user)
    assert (out / TRAJECTORY_NAME).read_text() == "old"
    assert os.readlink(out / SUMMARY_NAME) == str(user) and user.read_text() == "the user's"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.json", "run"]
