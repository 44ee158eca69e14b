"""Which of our outputs a folder is (sim/outputs/kinds.py): each kind's own files and nothing
else may be replaced; a folder is one of our outputs (which nothing may be written into) only
with the file its kind alone writes; a target's nearest enclosing output is found."""

from __future__ import annotations

from pathlib import Path

import pytest

from sim.outputs.kinds import (
    CHUNKS_DIR,
    FIGURE_FILES,
    RUN_FILES,
    STATE_NAME,
    SUMMARY_NAME,
    TRAJECTORY_NAME,
    TUNE_NAME,
    WEIGHTS_NAME,
    WORK_DIR,
    enclosing_output,
    is_figure_directory,
    is_run_directory,
    is_sweep_directory,
    is_tune_directory,
    output_kind,
)


def _make(folder: Path, *names: str) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    for name in names:
        (folder / name).parent.mkdir(parents=True, exist_ok=True)
        (folder / name).write_text("x", encoding="utf-8")
    return folder


def test_each_kind_replaces_only_its_own_files(tmp_path):
    run = _make(tmp_path / "run", *sorted(RUN_FILES))
    assert is_run_directory(run) and not is_tune_directory(run)
    assert not is_run_directory(_make(tmp_path / "run2", TRAJECTORY_NAME, "notes.txt"))
    tune = _make(tmp_path / "tune", TUNE_NAME, WEIGHTS_NAME)
    assert is_tune_directory(tune) and not is_run_directory(tune)
    figs = _make(tmp_path / "figs", *sorted(FIGURE_FILES)[:3])
    assert is_figure_directory(figs) and not is_sweep_directory(figs)
    sweep = _make(
        tmp_path / "sweep",
        STATE_NAME,
        "results.parquet",
        SUMMARY_NAME,
        "figures/a.png",
        "worst/mc_0001.toml",
        f"{WORK_DIR}/{CHUNKS_DIR}/runs-0000000-4.parquet",
        ".results.parquet.partial-123-abc",  # a killed writer's temporary is the sweep's
    )
    assert is_sweep_directory(sweep)
    assert not is_sweep_directory(_make(tmp_path / "sweep2", "worst/mc_0001/summary.json"))
    # An empty folder is every kind's to replace.
    empty = _make(tmp_path / "empty")
    assert all(t(empty) for t in (is_run_directory, is_sweep_directory, is_tune_directory))


@pytest.mark.parametrize(
    ("names", "kind"),
    [
        ((TRAJECTORY_NAME, SUMMARY_NAME), "run directory"),
        ((STATE_NAME, "results.parquet"), "sweep directory"),
        ((f"{WORK_DIR}/{STATE_NAME}",), "sweep directory"),
        ((TUNE_NAME, WEIGHTS_NAME), "tune directory"),
        (("attitude.png",), "figure directory"),
        # A user's folder that happens to hold a file of one of ours is nobody's output.
        ((SUMMARY_NAME,), None),
        (("results.parquet",), None),
        ((WEIGHTS_NAME,), None),
        ((), None),
        ((TRAJECTORY_NAME, "notes.txt"), None),
    ],
)
def test_an_output_is_told_by_the_file_only_its_kind_writes(tmp_path, names, kind):
    assert output_kind(_make(tmp_path / "f", *names)) == kind


def test_the_nearest_enclosing_output_is_found(tmp_path):
    run = _make(tmp_path / "a" / "run", TRAJECTORY_NAME, SUMMARY_NAME)
    assert enclosing_output(run / "x.json") == ("run directory", run)
    assert enclosing_output(run / "deeper" / "still" / "x.json") == ("run directory", run)
    sweep = _make(tmp_path / "s", STATE_NAME)
    inner = _make(sweep / "worst")
    assert enclosing_output(inner / "r" / "x") == ("sweep directory", sweep)
    assert enclosing_output(tmp_path / "a" / "other" / "x.json") is None
    assert enclosing_output(run) is None  # the target itself is its writer's to judge


@pytest.mark.parametrize(
    ("names", "link", "test"),
    [
        ((SUMMARY_NAME,), TRAJECTORY_NAME, is_run_directory),
        ((TRAJECTORY_NAME,), SUMMARY_NAME, is_run_directory),
        ((WEIGHTS_NAME,), TUNE_NAME, is_tune_directory),
        ((), "attitude.png", is_figure_directory),
        ((STATE_NAME,), "results.parquet", is_sweep_directory),
        (("results.parquet",), STATE_NAME, is_sweep_directory),
        ((STATE_NAME,), "worst/mc_0001.toml", is_sweep_directory),
        ((STATE_NAME,), f"{WORK_DIR}/{CHUNKS_DIR}/runs-0000000-4.parquet", is_sweep_directory),
    ],
)
def test_a_symlinked_file_makes_a_folder_no_output_of_ours(tmp_path, names, link, test):
    """One of a kind's own names, at the top or deeper, but a symbolic link to a user's file:
    the folder is not that kind's to replace, nor an output of ours (the link is the user's
    arrangement). The same folder with the real file is."""
    user = tmp_path / "user.txt"
    user.write_text("the user's", encoding="utf-8")
    real = _make(tmp_path / "real", *names, link)
    assert test(real)
    folder = _make(tmp_path / "f", *names)
    (folder / link).parent.mkdir(parents=True, exist_ok=True)
    (folder / link).symlink_to(user)
    assert (folder / link).is_file()  # through the link: a regular file to a naive test
    assert not test(folder)
    assert output_kind(folder) is None
    assert enclosing_output(folder / "x.json") is None


def test_a_symlinked_folder_inside_a_sweep_makes_it_no_sweep(tmp_path):
    """A sweep's figures/ (or worst/, .work/) that is a link to a user's folder of figures."""
    user = _make(tmp_path / "user_figures", "a.png")
    for name in ("figures", "worst", WORK_DIR):
        sweep = _make(tmp_path / f"sweep_{name}", STATE_NAME)
        (sweep / name).symlink_to(user, target_is_directory=True)
        assert not is_sweep_directory(sweep), name
        assert output_kind(sweep) is None
    # A folder that is itself a link is no output either.
    run = _make(tmp_path / "run", TRAJECTORY_NAME, SUMMARY_NAME)
    (tmp_path / "run_link").symlink_to(run, target_is_directory=True)
    assert output_kind(run) == "run directory" and output_kind(tmp_path / "run_link") is None
