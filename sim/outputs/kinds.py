"""What each of the project's output directories holds, by name: a run's, a sweep's, a tune's
and a figure set's. A writer replaces a previous output of its own kind (`is_run_directory`,
...) and writes nothing into another command's (`enclosing_output`, which the atomic writer
asks of every target an option names, sim/outputs/atomic.py): a file written into a run
directory would make it no longer a run directory, which the next `auvsim run` there would
then refuse to replace. A symbolic link anywhere in a folder makes it nobody's output: the
link, and what it points to, are a user's arrangement, never replaced.

Names only: the modules that write each kind (sim/outputs/files.py, sweep_files.py,
tune_files.py, plots.py) take their file names from here."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

# --- a run directory (`auvsim run`) ------------------------------------------------------------
TRAJECTORY_NAME = "trajectory.csv"
SUMMARY_NAME = "summary.json"
RRD_NAME = "recording.rrd"
RUN_FILES = frozenset({TRAJECTORY_NAME, SUMMARY_NAME, RRD_NAME})

# --- a tune directory (`auvsim tune`) ----------------------------------------------------------
WEIGHTS_NAME = "weights.toml"
GAINS_NAME = "gains.toml"
TUNE_NAME = "tune.json"
PLOT_NAME = "convergence.png"
TUNE_FILES = frozenset({WEIGHTS_NAME, GAINS_NAME, TUNE_NAME, PLOT_NAME})

# --- a figure directory (`auvsim plot`) --------------------------------------------------------
FIGURE_STEMS = (
    "control_outputs",
    "angular_velocities",
    "attitude",
    "trajectory_3d",
    "propeller_speeds",
)
# Drawn only for runs that navigate ([navigation]: the error against its 2 sigma).
NAVIGATION_FIGURE_STEM = "navigation"
FIGURE_FORMATS = ("png", "pdf", "svg")
FIGURE_FILES = frozenset(
    f"{stem}.{fmt}" for stem in (*FIGURE_STEMS, NAVIGATION_FIGURE_STEM) for fmt in FIGURE_FORMATS
)

# --- a sweep directory (`auvsim sweep`) --------------------------------------------------------
STATE_NAME = "sweep.json"
RESULTS_NAME = "results.parquet"
SWEEP_SUMMARY_NAME = SUMMARY_NAME
WORK_DIR = ".work"
CHUNKS_DIR = "chunks"
FIGURES_DIR = "figures"
WORST_DIR = "worst"
CHUNK_PREFIX = "runs-"
_FIGURE_SUFFIXES = tuple(f".{fmt}" for fmt in FIGURE_FORMATS)

# The atomic writer's temporary siblings (".<name>.partial-<pid>-..."): they may outlive a
# killed writer inside an output, and are the writer's, not another command's.
PARTIAL_MARK = ".partial-"


def _partial(name: str) -> bool:
    return name.startswith(".") and PARTIAL_MARK in name


def holds_only(names: frozenset[str]) -> Callable[[Path], bool]:
    """A test for a directory that holds nothing but regular files named in `names` (an empty
    one too): a previous output that may be replaced whole."""

    def test(path: Path) -> bool:
        try:
            entries = list(path.iterdir())
        except OSError:
            return False
        return all(e.name in names and e.is_file() and not e.is_symlink() for e in entries)

    return test


is_run_directory = holds_only(RUN_FILES)
is_tune_directory = holds_only(TUNE_FILES)
is_figure_directory = holds_only(FIGURE_FILES)


def _holds_only(folder: Path, allowed: Callable[[Path], bool]) -> bool:
    # A link is never ours, at any depth: a folder holding one is a user's arrangement.
    return (
        folder.is_dir()
        and not folder.is_symlink()
        and all(not e.is_symlink() and (_partial(e.name) or allowed(e)) for e in folder.iterdir())
    )


def _sweep_entry(e: Path) -> bool:
    if e.name in (STATE_NAME, RESULTS_NAME, SWEEP_SUMMARY_NAME):
        return e.is_file()
    if e.name == FIGURES_DIR:
        return _holds_only(e, lambda f: f.is_file() and f.suffix in _FIGURE_SUFFIXES)
    if e.name == WORST_DIR:
        return _holds_only(e, lambda f: f.is_file() and f.suffix == ".toml")
    if e.name == WORK_DIR:
        return _holds_only(e, _work_entry)
    return False


def _work_entry(f: Path) -> bool:
    if f.name == STATE_NAME:
        return f.is_file()
    return f.name == CHUNKS_DIR and _holds_only(
        f, lambda c: c.is_file() and c.name.startswith(CHUNK_PREFIX) and c.suffix == ".parquet"
    )


def is_sweep_directory(path: Path) -> bool:
    """A folder holding nothing but a sweep's files (or nothing): what a sweep may replace."""
    try:
        return _holds_only(path, _sweep_entry)
    except OSError:
        return False


def _signed(test: Callable[[Path], bool], *marks: str) -> Callable[[Path], bool]:
    """A kind's test for a folder that is one of its outputs, not merely could be: nothing but
    its files, and among them the file only it writes (a folder of a user's holding just a
    summary.json is nobody's output)."""

    def signed(path: Path) -> bool:
        return any((path / m).is_file() for m in marks) and test(path)

    return signed


# Every kind of output directory by the name errors give it, told by its signature files.
OUTPUT_DIRECTORIES: dict[str, Callable[[Path], bool]] = {
    "run directory": _signed(is_run_directory, TRAJECTORY_NAME),
    "sweep directory": _signed(is_sweep_directory, STATE_NAME, f"{WORK_DIR}/{STATE_NAME}"),
    "tune directory": _signed(is_tune_directory, TUNE_NAME),
    "figure directory": _signed(is_figure_directory, *sorted(FIGURE_FILES)),
}


def output_kind(path: Path) -> str | None:
    """The kind of our outputs a directory is, or None (an empty one is nobody's)."""
    try:
        if not path.is_dir() or path.is_symlink():
            return None
    except OSError:
        return None
    return next((kind for kind, test in OUTPUT_DIRECTORIES.items() if test(path)), None)


def enclosing_output(target: Path) -> tuple[str, Path] | None:
    """The output directory of ours that `target` lies inside (its kind and path), the
    nearest first, or None. Only the existing folders above `target` are asked."""
    for folder in Path(target).absolute().parents:
        kind = output_kind(folder)
        if kind is not None:
            return kind, folder
    return None
