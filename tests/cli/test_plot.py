"""`auvsim plot` (sim/cli/plot.py): the five figures of the runs written pixel for pixel,
and bad options or targets exit 2 with one line and write nothing."""

from __future__ import annotations

import io

import numpy as np
import pytest
from matplotlib.image import imread

from sim.cli import main
from sim.outputs.plots import (
    DPI,
    FIGURE_NAMES,
    FIGURE_SIZE_PX,
    figures,
    load_runs,
)


def test_plot_writes_the_five_figures_of_the_runs(runs, written):
    """The files are the five figures of these runs, pixel for pixel, at the stated size (and
    `test_every_figure_plots_the_runs_columns` holds what the figures show)."""
    assert sorted(p.name for p in written.iterdir()) == sorted(FIGURE_NAMES)
    figs = figures(load_runs(runs))
    alone = figures(load_runs(runs[:1]))
    for name in FIGURE_NAMES:
        img = imread(written / name)
        assert img.shape[:2] == (FIGURE_SIZE_PX[1], FIGURE_SIZE_PX[0]) == (900, 1200), name
        np.testing.assert_array_equal(img, _rendered(figs[name]), err_msg=name)
        # The second run is in the picture: without it the pixels differ.
        assert not np.array_equal(img, _rendered(alone[name])), name


def _rendered(fig) -> np.ndarray:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI)
    buf.seek(0)
    return imread(buf)


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--format", "gif"], "invalid choice: 'gif'"),
        (["--dpi", "0"], "--dpi: must be a resolution in 10..1200"),
        (["--dpi", "nan"], "--dpi: must be a resolution"),
    ],
)
def test_bad_format_or_dpi_exits_2(runs, tmp_path, capsys, args, needle):
    out = tmp_path / "figs"
    assert _run_plot(str(runs[1]), "--out", str(out), *args) == 2
    assert needle in capsys.readouterr().err
    assert not out.exists()


def _run_plot(*args: str) -> int:
    try:
        return main(["plot", *args])
    except SystemExit as exc:  # argparse's own usage errors
        return int(exc.code)


def test_label_count_must_match(runs, tmp_path, capsys):
    out = tmp_path / "figs"
    assert _run_plot(str(runs[0]), str(runs[1]), "--out", str(out), "--label", "a") == 2
    assert "--label: give one label per run directory (2); got 1" in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.parametrize(
    ("out", "needle"),
    [
        (lambda d: d / "file", "file: --out: exists and is not a directory"),
        (lambda d: d / "file" / "figs", "figs: --out: cannot be created: "),
    ],
    ids=["a-file", "under-a-file"],
)
def test_a_bad_out_exits_2_and_writes_nothing(runs, tmp_path, capsys, out, needle):
    (tmp_path / "file").write_text("x")
    assert _run_plot(str(runs[1]), "--out", str(out(tmp_path))) == 2
    err = capsys.readouterr().err.strip()
    assert needle in err and len(err.splitlines()) == 1, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]
    assert (tmp_path / "file").read_text() == "x"
