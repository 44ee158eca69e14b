"""The project's one atomic writer: every output (a run directory, a recording, a figure set,
a check report) is written into a hidden temporary sibling, flushed to disk and renamed into
place, so an interrupted or failed write never leaves a half-written output behind.

The rules (README, "Outputs"):

- **Checked first.** `check_target` says, before any work, whether a target can be written:
  bad input (`InputError` naming the option) if it is a symbolic link, if something that is
  not a previous output of the same kind is in the way, if it lies inside a file, or if its
  place cannot be written (read-only, no permission: a probe directory is made and removed).
- **Replaced whole.** A directory target is replaced as a whole, never merged: on Linux the
  new directory and the old one swap names in one `renameat2(RENAME_EXCHANGE)`, so a reader
  sees the old set or the new one; then the old one is removed. A file target is replaced
  by `os.replace`. Concurrent writers to one target leave one complete set: the last one's.
- **Only what we wrote.** An existing target is replaced only when `replaceable(path)` says
  it is a previous output of the same kind (a run directory holding nothing but a run's
  files, a Rerun recording, ...). The current directory, its ancestors and mount points are
  never replaced: `--out .` or `--out ~` is bad input, not a deletion. Nothing a user names
  is written inside another of our outputs (`sim.outputs.kinds.enclosing_output`: a figure
  written into a run directory would make it no longer one).
- **Durable.** Every file is fsync'd before the rename, and the parent directory after it.
- **Cleaned up.** The temporary sibling is removed on any error, and on SIGINT or SIGTERM
  (the CLI turns SIGTERM into the same exception as Ctrl-C, sim/cli/__init__.py). A process
  killed outright (SIGKILL, a power cut) leaves its sibling behind: the next writer to the
  same target removes the siblings whose process is gone (their name holds the pid).
- **Names the system takes.** A path component over the system's limit (255 bytes on
  Linux) is bad input naming the option, as is any other path the system refuses.
"""

from __future__ import annotations

import ctypes
import errno
import os
import shutil
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

from sim.errors import InputError, shown_path
from sim.outputs.kinds import PARTIAL_MARK, enclosing_output

# renameat2(2) (Linux >= 3.15, glibc >= 2.28): swap two paths atomically.
_AT_FDCWD = -100
_RENAME_EXCHANGE = 2
_PARTIAL = PARTIAL_MARK
# Writers racing for one target retry the publication this many times.
_PUBLISH_ATTEMPTS = 16


def _fsync(path: Path) -> None:
    """Flush a file, or a directory's files and entries, to disk before a rename publishes it."""
    if path.is_dir():
        for child in path.iterdir():
            _fsync(child)
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _fsync_dir(path: Path) -> None:
    """Flush a directory's entries (a rename in it) to disk; some filesystems refuse."""
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _exchange(a: Path, b: Path) -> bool:
    """Swap the names `a` and `b` atomically; False if the system cannot (then nothing moved).
    Raises FileNotFoundError if either is gone."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        renameat2 = libc.renameat2
    except (OSError, AttributeError):
        return False
    renameat2.argtypes = [
        ctypes.c_int,
        ctypes.c_char_p,
        ctypes.c_int,
        ctypes.c_char_p,
        ctypes.c_uint,
    ]
    if renameat2(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    err = ctypes.get_errno()
    if err == errno.ENOENT:
        raise FileNotFoundError(err, os.strerror(err), str(b))
    if err in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP, errno.EOPNOTSUPP):
        return False
    raise OSError(err, os.strerror(err), str(b))


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process
        return True
    return True


def remove_stale_siblings(target: Path) -> list[Path]:
    """Remove the temporary siblings of `target` whose writer process is gone (killed before
    it could clean up); those of live processes stay. Returns what was removed."""
    prefix = f".{target.name}{_PARTIAL}"
    removed = []
    try:
        entries = list(target.parent.iterdir())
    except OSError:
        return removed
    for entry in entries:
        if not entry.name.startswith(prefix):
            continue
        pid_text = entry.name[len(prefix) :].split("-", 1)[0]
        if pid_text.isdigit() and not _pid_alive(int(pid_text)):
            _remove(entry)
            removed.append(entry)
    return removed


def _name_problem(target: Path) -> str | None:
    """Why the system would refuse `target`'s name, or None."""
    try:
        limit = os.pathconf(
            next((p for p in (target, *target.parents) if p.exists()), "."), "PC_NAME_MAX"
        )
    except (OSError, ValueError):
        limit = 255
    for part in target.parts:
        size = len(os.fsencode(part))
        if size > limit:
            return f"has a name of {size} bytes (the system's limit is {limit})"
    return None


def _protected(target: Path) -> str | None:
    """Why `target` (an existing directory) must never be replaced, or None."""
    real = target.resolve()
    cwd = Path.cwd().resolve()
    if real == cwd or real in cwd.parents:
        return "is the current directory or one of its parents"
    if real == Path(real.anchor) or os.path.ismount(real):
        return "is a mount point"
    try:
        home = Path.home().resolve()
    except (RuntimeError, KeyError):  # no home directory known
        return None
    if real == home or real in home.parents:
        return "is the home directory or one of its parents"
    return None


def check_target(
    target: str | Path,
    *,
    directory: bool = False,
    option: str | None = None,
    replaceable: Callable[[Path], bool] | None = None,
    what: str = "output",
) -> Path:
    """`target` if it can be written (and, if it exists, replaced), else `InputError` naming
    `option`. Writes nothing that stays (a probe directory is made and removed)."""
    target = Path(target)
    problem = _name_problem(target)
    if problem:
        raise InputError(target, option, problem)
    try:
        return _check_target(target, directory, option, replaceable, what)
    except OSError as exc:  # whatever the system says of the path itself
        raise InputError(target, option, f"cannot be written: {exc.strerror or exc}") from None


def _check_target(
    target: Path,
    directory: bool,
    option: str | None,
    replaceable: Callable[[Path], bool] | None,
    what: str,
) -> Path:
    if target.is_symlink():
        raise InputError(target, option, "is a symbolic link; give the path itself")
    if target.exists():
        if directory and not target.is_dir():
            raise InputError(target, option, f"exists and is not a directory (the {what} is one)")
        if not directory and not target.is_file():
            raise InputError(target, option, f"exists and is not a file (the {what} is one)")
        if directory and (reason := _protected(target)):
            raise InputError(target, option, f"{reason}: it is never replaced")
        if replaceable is None or not replaceable(target):
            kind = f"a previous {what}" + (" or an empty directory" if directory else "")
            raise InputError(
                target,
                option,
                f"exists and is not a previous {what}: only {kind} is replaced; give another path",
            )
    if option is not None and (inside := enclosing_output(target)):
        kind, folder = inside
        raise InputError(
            target,
            option,
            f"lies inside a {kind} ({shown_path(folder)}): writing there would change that "
            "output; give a path outside it",
        )
    ancestor = target.parent
    while not ancestor.exists():
        if ancestor.is_symlink():  # a dangling link on the way
            raise InputError(target, option, f"{ancestor} is a broken symbolic link")
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise InputError(target, option, f"cannot be created: {ancestor} is not a directory")
    try:
        probe = tempfile.mkdtemp(prefix=".auvsim-probe-", dir=ancestor)
        os.rmdir(probe)
    except OSError as exc:
        raise InputError(
            target, option, f"cannot be written: {ancestor}: {exc.strerror or exc}"
        ) from None
    return target


def _publish_directory(tmp: Path, target: Path, check: Callable[[], None]) -> None:
    """Put the directory `tmp` at `target`, replacing a previous one whole; afterwards `tmp`
    holds the old content (or nothing)."""
    for _ in range(_PUBLISH_ATTEMPTS):
        if os.path.lexists(target):
            check()  # still something we may replace
            try:
                if _exchange(tmp, target):
                    return
            except FileNotFoundError:
                continue  # another writer moved it away: try again
            # No atomic exchange here: move the old one aside, then the new one in.
            old = Path(tempfile.mkdtemp(prefix=f".{target.name}.old-", dir=target.parent))
            os.rmdir(old)
            try:
                os.rename(target, old)
            except FileNotFoundError:
                continue
            os.rename(tmp, target)
            os.rename(old, tmp)
            return
        try:
            os.rename(tmp, target)
            return
        except OSError as exc:  # another writer created it in between
            if exc.errno not in (errno.ENOTEMPTY, errno.EEXIST):
                raise
    raise OSError(errno.EBUSY, "too many concurrent writers", str(target))


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    elif os.path.lexists(path):
        try:
            path.unlink()
        except FileNotFoundError:
            pass


@contextmanager
def atomic_target(
    target: str | Path,
    *,
    directory: bool = False,
    option: str | None = None,
    replaceable: Callable[[Path], bool] | None = None,
    what: str = "output",
) -> Iterator[Path]:
    """Yield a temporary path beside `target` to write into (a directory with `directory`);
    when the block succeeds it is flushed and renamed onto `target`, replacing a previous
    output whole; on any error (or Ctrl-C, or SIGTERM in the CLI) it is removed.

    An existing `target` is replaced only if `replaceable(target)` holds (see the module's
    rules); else, and if the place cannot be written, `InputError` naming `option`, before
    the block runs and again before the rename."""
    target = Path(target)

    def check() -> None:
        check_target(target, directory=directory, option=option, replaceable=replaceable, what=what)

    check()
    remove_stale_siblings(target)
    # The folders made for the target go again if the write fails.
    made = [p for p in (target.parent, *target.parent.parents) if not p.exists()]
    target.parent.mkdir(parents=True, exist_ok=True)
    prefix = f".{target.name}{_PARTIAL}{os.getpid()}-"
    # mkdtemp and mkstemp make private (0700, 0600) entries; the output gets the usual mode.
    umask = os.umask(0)
    os.umask(umask)
    if directory:
        tmp = Path(tempfile.mkdtemp(prefix=prefix, dir=target.parent))
        os.chmod(tmp, 0o777 & ~umask)
    else:
        fd, name = tempfile.mkstemp(prefix=prefix, dir=target.parent)
        os.close(fd)
        tmp = Path(name)
        os.chmod(tmp, 0o666 & ~umask)
    try:
        yield tmp
        _fsync(tmp)
        if directory:
            _publish_directory(tmp, target, check)
        else:
            check()
            os.replace(tmp, target)
        _fsync_dir(target.parent)
    except BaseException:
        _remove(tmp)
        for folder in made:  # deepest first
            try:
                folder.rmdir()
            except OSError:
                break
        raise
    finally:
        _remove(tmp)
