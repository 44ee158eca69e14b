"""Outputs are all-or-nothing and stay where they belong (sim/outputs/atomic.py): the target is
checked before the run, a run directory is replaced whole, `--rrd` is part of the same
all-or-nothing, concurrent writers leave one complete set, files are fsync'd before the
rename, SIGTERM cleans up like SIGINT, names stay inside out/, and the same scenario gives
the same bytes of summary.json however its path was typed."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import pytest

import sim.cli.run as cli_run
import sim.outputs.atomic as atomic
import sim.outputs.files as files
from sim.cli import main
from sim.errors import InputError
from sim.outputs.files import write_atomically

from .conftest import MODELS, ROOT, SCENARIOS

CRUISE = SCENARIOS / "open_loop_cruise.toml"
SHORT = (
    CRUISE.read_text()
    .replace("duration_s = 30.0", "duration_s = 1.0")
    .replace('name = "open_loop_cruise"', 'name = "short"')
)


def _listing(root: Path) -> dict[str, bytes | None]:
    """Every path under `root` (hidden ones too) with its bytes (None for a directory)."""
    out = {}
    for p in sorted(root.rglob("*")):
        out[str(p.relative_to(root))] = None if p.is_dir() else p.read_bytes()
    return out


@pytest.fixture
def short(tmp_path) -> Path:
    path = tmp_path / "short.toml"
    path.write_text(SHORT)
    return path


@pytest.fixture
def no_run(monkeypatch):
    """Fail if the simulation starts: the targets must be refused before it."""

    def refuse(*args, **kwargs):
        raise AssertionError("the run started before the output target was checked")

    monkeypatch.setattr(cli_run, "run_scenario", refuse)


# --- the target is checked first ----------------------------------------------------------
def _in_the_way(tmp_path: Path, case: str) -> tuple[list[str], str]:
    """Set up an output target that must be refused: (extra CLI args, the message part)."""
    if case == "file":
        (tmp_path / "target").write_text("mine")
        return ["--out", str(tmp_path / "target")], "--out: exists and is not a directory"
    if case == "other-files":
        (tmp_path / "target").mkdir()
        (tmp_path / "target" / "notes.txt").write_text("mine")
        (tmp_path / "target" / "summary.json").write_text("{}")
        return ["--out", str(tmp_path / "target")], "--out: exists and is not a previous run"
    if case == "a-subdirectory":
        (tmp_path / "target" / "data").mkdir(parents=True)
        return ["--out", str(tmp_path / "target")], "--out: exists and is not a previous run"
    if case == "inside-a-file":
        (tmp_path / "target").write_text("mine")
        return ["--out", str(tmp_path / "target" / "run")], "is not a directory"
    if case == "read-only-place":
        return ["--out", "/proc/auvsim-test/run"], "--out: cannot be written"
    if case == "symlink":
        (tmp_path / "real").mkdir()
        (tmp_path / "target").symlink_to(tmp_path / "real")
        return ["--out", str(tmp_path / "target")], "--out: is a symbolic link"
    if case == "rrd-not-a-recording":
        (tmp_path / "target.rrd").write_text("mine")
        return [
            "--out",
            str(tmp_path / "run"),
            "--rrd",
            str(tmp_path / "target.rrd"),
        ], "--rrd: exists and is not a previous Rerun recording"
    if case == "rrd-directory":
        (tmp_path / "target.rrd").mkdir()
        return [
            "--out",
            str(tmp_path / "run"),
            "--rrd",
            str(tmp_path / "target.rrd"),
        ], "--rrd: exists and is not a file"
    raise ValueError(case)


CASES = [
    "file",
    "other-files",
    "a-subdirectory",
    "inside-a-file",
    "read-only-place",
    "symlink",
    "rrd-not-a-recording",
    "rrd-directory",
]


@pytest.mark.parametrize("case", CASES)
def test_a_bad_target_is_exit_2_before_the_run(tmp_path, capsys, short, no_run, case):
    work = tmp_path / "work"
    work.mkdir()
    args, needle = _in_the_way(work, case)
    before = _listing(tmp_path)
    assert main(["run", str(short), *args]) == 2
    err = capsys.readouterr().err.strip()
    assert needle in err and len(err.splitlines()) == 1, err
    assert _listing(tmp_path) == before  # nothing written, nothing removed


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes through permission bits")
def test_an_unwritable_directory_is_exit_2(tmp_path, capsys, short, no_run):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        assert main(["run", str(short), "--out", str(locked / "run")]) == 2
        assert "--out: cannot be written" in capsys.readouterr().err
    finally:
        locked.chmod(0o700)


@pytest.mark.parametrize("where", [".", "..", "~"])
def test_the_current_directory_and_home_are_never_replaced(
    tmp_path, capsys, monkeypatch, short, no_run, where
):
    cwd = tmp_path / "empty" / "cwd"
    cwd.mkdir(parents=True)
    monkeypatch.chdir(cwd)
    monkeypatch.setenv("HOME", str(tmp_path / "empty"))
    target = os.path.expanduser(where)
    assert main(["run", str(short), "--out", target]) == 2
    assert "--out: is the " in capsys.readouterr().err
    assert cwd.is_dir() and list(cwd.iterdir()) == []


def test_check_json_target_is_checked_before_the_run(tmp_path, capsys, monkeypatch):
    import sim.cli.check as cli_check

    monkeypatch.setattr(cli_check, "check_scenario", lambda s: pytest.fail("the run started"))
    report = tmp_path / "notes.json"
    report.write_text('{"mine": true}')
    assert main(["check", str(CRUISE), "--json", str(report)]) == 2
    assert "--json: exists and is not a previous check report" in capsys.readouterr().err
    assert report.read_text() == '{"mine": true}'


# --- a run directory is replaced whole ------------------------------------------------------
def test_a_no_rrd_run_replaces_the_old_run_directory_whole(tmp_path, short):
    out = tmp_path / "run"
    assert main(["run", str(short), "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == [
        "recording.rrd",
        "summary.json",
        "trajectory.csv",
    ]
    longer = tmp_path / "longer.toml"
    longer.write_text(SHORT.replace("duration_s = 1.0", "duration_s = 2.0"))
    assert main(["run", str(longer), "--out", str(out), "--no-rrd"]) == 0
    # Only the new run's files: the old recording is gone with the old directory.
    assert sorted(p.name for p in out.iterdir()) == ["summary.json", "trajectory.csv"]
    assert json.loads((out / "summary.json").read_text())["rows"] == 21
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def test_an_empty_directory_is_a_target(tmp_path, short):
    out = tmp_path / "run"
    out.mkdir()
    assert main(["run", str(short), "--out", str(out), "--no-rrd"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["summary.json", "trajectory.csv"]


def test_a_failing_write_leaves_the_old_run_and_no_temporary(tmp_path, short, monkeypatch, capsys):
    """A write that fails (a full disk) is exit 2 naming the option, and leaves the previous
    run as it was and no temporary behind."""
    out = tmp_path / "run"
    assert main(["run", str(short), "--out", str(out), "--no-rrd"]) == 0
    before = _listing(tmp_path)

    def broken(result, path):
        Path(path).write_bytes(b"RRF2 half a recording")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(files, "write_recording", broken)
    capsys.readouterr()
    assert main(["run", str(short), "--out", str(out)]) == 2
    assert "--out: cannot be written: No space left on device" in capsys.readouterr().err
    assert _listing(tmp_path) == before


@pytest.mark.parametrize("failing", ["recording", "trajectory"])
def test_rrd_elsewhere_is_part_of_the_same_all_or_nothing(
    tmp_path, short, monkeypatch, capsys, failing
):
    out, rrd = tmp_path / "run", tmp_path / "rec" / "short.rrd"

    def broken(*args, **kwargs):
        raise OSError(28, "No space left on device")

    if failing == "recording":
        monkeypatch.setattr(files, "write_recording", broken)
    else:
        monkeypatch.setattr(files, "trajectory_csv", broken)
    assert main(["run", str(short), "--out", str(out), "--rrd", str(rrd)]) == 2
    assert "cannot be written: No space left on device" in capsys.readouterr().err
    assert not out.exists() and not rrd.exists()
    # Nothing: not even the folder made for the recording.
    assert sorted(p.name for p in tmp_path.rglob("*")) == ["short.toml"]


def test_rrd_elsewhere_replaces_a_previous_recording(tmp_path, short):
    out, rrd = tmp_path / "run", tmp_path / "short.rrd"
    assert main(["run", str(short), "--out", str(out), "--rrd", str(rrd)]) == 0
    first = rrd.read_bytes()
    assert first[:3] == b"RRF"
    assert main(["run", str(short), "--out", str(out), "--rrd", str(rrd)]) == 0
    assert rrd.read_bytes()[:3] == b"RRF"
    assert sorted(p.name for p in out.iterdir()) == ["summary.json", "trajectory.csv"]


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


# --- names stay inside out/ ----------------------------------------------------------------------
@pytest.mark.parametrize("name", ["..", "."])
def test_a_scenario_name_cannot_leave_out(tmp_path, capsys, monkeypatch, name, no_run):
    monkeypatch.chdir(tmp_path)
    path = tmp_path / "escape.toml"
    path.write_text(SHORT.replace('name = "short"', f'name = "{name}"'))
    assert main(["run", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert "escape.toml: name: " in err and "outside out/" in err and len(err.splitlines()) == 1
    assert [p.name for p in tmp_path.iterdir()] == ["escape.toml"]


def test_the_default_run_directory_is_out_slash_name(tmp_path, monkeypatch, short):
    monkeypatch.chdir(tmp_path)
    assert main(["run", str(short), "--no-rrd"]) == 0
    assert sorted(p.name for p in (tmp_path / "out" / "short").iterdir()) == [
        "summary.json",
        "trajectory.csv",
    ]


def test_default_run_dir_from_the_api():
    from sim import default_run_dir, load_scenario

    assert default_run_dir(load_scenario(CRUISE)) == Path("out") / "open_loop_cruise"


# --- same scenario, same bytes -----------------------------------------------------------------
def test_summary_bytes_do_not_depend_on_how_the_path_was_typed(tmp_path, monkeypatch):
    """A variant (`extends`) with a relative coefficient path and an override, reached by five
    path strings from two working directories: one summary.json."""
    (tmp_path / "models").symlink_to(MODELS)
    scen = tmp_path / "scen"
    scen.mkdir()
    (scen / "base.toml").write_text(
        SHORT.replace(
            "[initial]\n", '[vehicle]\ncoefficients = "../models/dusauv.toml"\n\n[initial]\n'
        )
    )
    (scen / "variant.toml").write_text(
        'extends = "base.toml"\nname = "variant"\n\n'
        "[vehicle.overrides.rigid_body]\nB_over_W = 1.0\n"
    )
    (tmp_path / "link").symlink_to(scen)
    runs = [
        (tmp_path, str(scen / "variant.toml")),
        (tmp_path, "scen/variant.toml"),
        (tmp_path, "scen/../scen/./variant.toml"),
        (tmp_path, "link/variant.toml"),
        (scen, "variant.toml"),
    ]
    summaries = []
    for i, (cwd, typed) in enumerate(runs):
        monkeypatch.chdir(cwd)
        out = tmp_path / "outs" / str(i)
        assert main(["run", typed, "--out", str(out), "--no-rrd"]) == 0
        summaries.append((out / "summary.json").read_bytes())
        # The trajectory too.
        assert (out / "trajectory.csv").read_bytes() == (
            tmp_path / "outs" / "0" / "trajectory.csv"
        ).read_bytes()
    assert all(s == summaries[0] for s in summaries)
    content = json.loads(summaries[0])
    assert content["scenario"]["file"] == str((scen / "variant.toml").resolve())
    assert content["parameters"]["provenance"]["rigid_body.B_over_W"].endswith(
        str((scen / "variant.toml").resolve())
    )


def test_errors_still_name_the_path_as_typed(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    Path("bad.toml").write_text(SHORT.replace("[run]\n", "[run]\nspeed = 3\n"))
    assert main(["run", "bad.toml"]) == 2
    assert capsys.readouterr().err.strip() == "auvsim: error: bad.toml: run.speed: unknown key"


def test_check_target_from_python_names_the_option(tmp_path):
    (tmp_path / "f").write_text("x")
    with pytest.raises(InputError, match="--out: exists and is not a directory"):
        atomic.check_target(tmp_path / "f", directory=True, option="--out")
