"""A sweep's figures: the minimum clearance to each boundary as a histogram with its margin,
and for each failing check a scatter of its most related input against the check's value.
matplotlib is imported inside the functions: only a finished sweep draws.

The scatter's axes are labelled from the sweep's column names (`input.initial.psi_deg`,
`clearance.basin_floor`, a check's id) by `axis_label`: a readable name and its unit, the unit
from the packaged parameter files where the key is theirs (the vehicle's coefficients, the
instruments, the LQ weights), from the check's signal for a paper check, else from the name's
suffix (`UNIT_SUFFIXES`)."""

from __future__ import annotations

import functools
import math
import textwrap
import tomllib
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from sim.outputs.atomic import atomic_target
from sim.paths import MODELS_DIR
from sim.run.paper_checks import SIGNAL_UNITS
from sim.study.sweep.stats import histogram

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure
    from matplotlib.text import Text

    from sim.run.sections.paper_checks import PaperCheck

_DPI = 100
# A title keeps this far (px) inside the figure's edges, so no glyph touches the border.
_TITLE_MARGIN_PX = 4.0
# Narrower than this (characters a line) a title is left as it is: a word would be split.
_MIN_TITLE_CHARS = 12
# matplotlib's transforms overflow for values near the largest float (1.8e308): a figure whose
# values reach beyond this magnitude draws them in a unit of a power of ten, named on its axis.
_PLOTTABLE = 1e300
# A number in a title: fixed-point below this magnitude, scientific notation above.
_FIXED_BELOW = 1e6
# Below this magnitude a three-decimal number shows as zero: "0.000", whatever its sign.
_ZERO_BELOW = 5e-4
# A scatter's points coloured by a list input's value (`[navigation.fixes] values = ["lbl",
# "none"]`), each value its colour, the values in sorted order; passing runs dots,
# failing ones crosses.
_CATEGORY_COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:purple", "tab:brown", "tab:pink")
# Inputs that name a run's random draws rather than cause anything (`[run] seed` per run).
_NOT_DRIVERS = ("input.run.seed",)
# An input column of these numpy kinds is a list of names or switches (objects and strings
# from the sweep's table, booleans).
_CATEGORICAL_KINDS = "OUSb"

# The project's naming convention: a key's suffix is its unit (docs/scenarios.md: `t_s`,
# `depth_m`, `psi_deg`, `speed_mps`, ...). Longest first: `_mps2` before `_mps` and `_s`.
UNIT_SUFFIXES = (
    ("_mps2", "m/s²"),
    ("_radps", "rad/s"),
    ("_per_s", "1/s"),
    ("_mps", "m/s"),
    ("_rps", "rev/s"),
    ("_deg", "deg"),
    ("_hz", "Hz"),
    ("_m", "m"),
    ("_s", "s"),
)
# Last words of a key that name a dimensionless quantity: the word stays in the label.
_DIMENSIONLESS_WORDS = ("probability", "factor")
# Where a sweep's inputs are keys of a packaged parameter file, that file gives their units
# (every key of these files carries one): {file: {table: the inputs' name for it}}.
_COEFFICIENT_SECTIONS = ("constants", "rigid_body", "added_mass", "damping", "thrust")
_INSTRUMENTS = ("gyro", "accel", "dvl", "depth", "compass", "lbl", "usbl")
_UNIT_FILES = {
    "dusauv/dusauv.toml": {s: s for s in _COEFFICIENT_SECTIONS},
    "sensors.toml": {i: f"sensors.{i}" for i in _INSTRUMENTS},
    "dusauv/dusauv_lq.toml": {"Q": "controller.Q", "R": "controller.R"},
}
# Inputs that are switches (lists of booleans, sim/study/sweep/spec.py), plotted as 0 and 1.
_SWITCHES = ("surface.", "navigation.dead_reckoning")
# [initial]'s keys (sim/study/sweep/axes.py), as a reader names them.
_INITIAL_NAMES = {
    "x": "north x",
    "y": "east y",
    "z": "depth z",
    "phi": "roll φ",
    "theta": "pitch θ",
    "psi": "heading ψ",
    "u": "surge speed u",
    "v": "sway speed v",
    "w": "heave speed w",
    "p": "roll rate p",
    "q": "pitch rate q",
    "r": "yaw rate r",
}


def _figure(width_in: float, height_in: float):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width_in, height_in), dpi=_DPI, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _save(fig, path: Path) -> Path:
    with atomic_target(path) as tmp:
        fig.savefig(tmp, format="png", dpi=_DPI)
    return path


def _inside(title: Text, fig: Figure) -> bool:
    box, frame, m = title.get_window_extent(), fig.bbox, _TITLE_MARGIN_PX
    return (
        box.x0 >= frame.x0 + m
        and box.x1 <= frame.x1 - m
        and box.y0 >= frame.y0 + m
        and box.y1 <= frame.y1 - m
    )


def fit_title(fig: Figure, ax: Axes, text: str, *, fontsize: float) -> Text:
    """`ax`'s title, its lines wrapped at spaces until the rendered title lies inside the
    figure: centred on the axes, a long one would be cut off at the figure's edges."""
    lines = text.split("\n")
    title = ax.set_title(text, fontsize=fontsize)
    width = max(len(line) for line in lines)
    while True:
        fig.draw_without_rendering()  # constrained layout places the title
        if _inside(title, fig) or width <= _MIN_TITLE_CHARS:
            return title
        box = title.get_window_extent()
        frame = fig.bbox.width - 2.0 * _TITLE_MARGIN_PX
        # The ratio of the widths is a first guess; a character less a line until it fits.
        width = max(_MIN_TITLE_CHARS, min(width - 1, int(width * frame / box.width)))
        wrapped = (
            textwrap.fill(line, width, break_long_words=False, break_on_hyphens=False)
            for line in lines
        )
        title.set_text("\n".join(wrapped))


def _with_unit(name: str, unit: str | None) -> str:
    if unit is None:
        return name
    return f"{name} ({'dimensionless' if unit == '1' else unit})"


def suffix_unit(key: str) -> tuple[str, str | None]:
    """(key without its unit suffix, the unit) by `UNIT_SUFFIXES`; (key, None) without one."""
    for suffix, unit in UNIT_SUFFIXES:
        if key.endswith(suffix) and len(key) > len(suffix):
            return key[: -len(suffix)], unit
    if key.endswith(_DIMENSIONLESS_WORDS):
        return key, "1"
    return key, None


@functools.cache
def _file_units() -> dict[str, str]:
    """{input name without `input.`: unit} of every key of the packaged parameter files."""
    out: dict[str, str] = {}
    for name, tables in _UNIT_FILES.items():
        with (MODELS_DIR / name).open("rb") as f:
            data = tomllib.load(f)
        for table, prefix in tables.items():
            for key, entry in data.get(table, {}).items():
                if isinstance(entry, dict) and isinstance(entry.get("unit"), str):
                    out[f"{prefix}.{key}"] = entry["unit"]
    return out


def _words(key: str) -> str:
    return key.replace("_", " ")


def input_label(column: str) -> str:
    """A sweep input column (`input.<name>`, sim/study/sweep/axes.py) as an axis label: a
    readable name and its unit (`input.initial.psi_deg` is "initial heading ψ (deg)")."""
    name = column.removeprefix("input.")
    section, _, key = name.partition(".")
    file_unit = _file_units().get(name)
    if section == "initial":
        base, unit = suffix_unit(key)
        return _with_unit(f"initial {_INITIAL_NAMES.get(base, _words(base))}", unit)
    if section in _COEFFICIENT_SECTIONS:
        return _with_unit(f"{_words(section)} {key}", file_unit)
    if section == "controller":
        return _with_unit(f"LQ weight {key}", file_unit)
    if section == "sensors":
        instrument, _, item = key.partition(".")
        base, unit = suffix_unit(item)
        return _with_unit(f"{instrument} {_words(base)}", file_unit or unit)
    if name.startswith(_SWITCHES):
        return f"{_words(section)} {_words(key)} (off 0, on 1)"
    if name == "run.seed":
        return "run seed (integer)"
    base, unit = suffix_unit(key)
    return _with_unit(f"{_words(section)} {_words(base)}".strip(), unit)


def check_label(check_id: str, check: PaperCheck | None = None) -> str:
    """A check's value as an axis label, with its unit: a basin margin's clearance
    (`clearance.<boundary>`, m), or a paper check's measured value as its kind measures it
    (`max_error` on depth over 15-19.9 s is "largest |depth error|, 15–19.9 s (m)")."""
    if check_id.startswith("clearance."):
        boundary = check_id.removeprefix("clearance.")
        # The sweep's column of it is clearance.<boundary>.min_m.
        return _with_unit(f"minimum clearance to the {_words(boundary)}", suffix_unit("min_m")[1])
    if check is None:
        return f"{_words(check_id)} (measured)"
    span = None
    if check.window_s is not None:
        span = f"{check.window_s[0]:g}–{check.window_s[1]:g} s"
    if check.kind == "all_saturated":
        return f"longest all-four saturation, {span} (s)"
    signal, unit = check.signal, SIGNAL_UNITS[check.signal]
    if check.kind == "error_at":
        return _with_unit(f"|{signal} error| at t = {check.t_s:g} s", unit)
    what = {
        "max_error": f"largest |{signal} error|",
        "min_in_window": f"lowest {signal}",
        "mean_in_window": f"mean {signal}",
    }[check.kind]
    return _with_unit(f"{what}, {span}", unit)


def axis_label(name: str) -> str:
    """A sweep column's or check's name as an axis label (`input_label`, `check_label`); a
    label already readable (anything else) as it is."""
    if name.startswith("input."):
        return input_label(name)
    bare = name.removesuffix(" (measured)")
    if bare.startswith("check.") and bare.endswith(".measured"):
        return check_label(bare.removeprefix("check.").removesuffix(".measured"))
    if bare.startswith("clearance."):
        return check_label(bare.removesuffix(".min_m"))
    return name


def plot_unit(*values: np.ndarray) -> float:
    """1, or the power of ten the figure's values are drawn in when their finite magnitude
    reaches beyond what matplotlib can transform (`_PLOTTABLE`)."""
    finite = [np.abs(v[np.isfinite(v)]) for v in values]
    big = max((float(v.max()) for v in finite if v.size), default=0.0)
    return 1.0 if big <= _PLOTTABLE else 10.0 ** math.floor(math.log10(big))


def _in_unit(label: str, unit: float) -> str:
    return label if unit == 1.0 else f"{label}, in units of {unit:.0e}"


def _number(x: float) -> str:
    """A title's number: three decimals (scientific beyond `_FIXED_BELOW`), and what rounds to
    zero written as zero: never "-0.000"."""
    if abs(x) < _ZERO_BELOW:
        x = 0.0
    return f"{x:.3f}" if abs(x) < _FIXED_BELOW else f"{x:.4g}"


def clearance_histograms(
    values: dict[str, np.ndarray], margins: dict[str, float | None], path: Path
) -> Path:
    """The clearances' histograms (`clearance_histograms_figure`), written to `path`."""
    return _save(clearance_histograms_figure(values, margins), path)


def clearance_histograms_figure(
    values: dict[str, np.ndarray], margins: dict[str, float | None]
) -> Figure:
    """One panel per boundary: the runs' minimum clearance (m), the margin as a red line, the
    least in the title (`_number`: never "-0.000"). Any finite values draw: the bins are
    `sim.study.sweep.stats.histogram`'s (values equal to within a few ulps are one bin), and
    values near the largest float are drawn in a unit of a power of ten (`plot_unit`)."""
    names = list(values)
    ncol = min(3, len(names))
    nrow = -(-len(names) // ncol)
    fig = _figure(4.0 * ncol, 3.0 * nrow)
    axes = fig.subplots(nrow, ncol, squeeze=False).ravel()
    for ax, name in zip(axes, names, strict=False):
        v = values[name][np.isfinite(values[name])]
        margin = margins.get(name)
        unit = plot_unit(v, np.array([np.nan if margin is None else margin]))
        if v.size:
            _, edges = histogram(v / unit, min(30, max(5, v.size // 2)))
            ax.hist(v / unit, bins=edges, color="tab:blue", alpha=0.8)
        if margin is not None:
            ax.axvline(margin / unit, color="tab:red", linestyle="--", label=f"margin {margin:g} m")
            below = int((v < margin).sum())
            ax.legend(loc="upper right", fontsize=8, title=f"{below} of {v.size} below")
        low = f"min {_number(float(v.min()))} m" if v.size else "no runs"
        ax.set_title(f"{name} ({low})", fontsize=9)
        ax.set_xlabel(_in_unit("minimum clearance (m)", unit))
        ax.set_ylabel("runs")
    for ax in axes[len(names) :]:
        ax.set_visible(False)
    return fig


def scatter_driver(related: Sequence[dict]) -> dict | None:
    """The input a failing check's scatter is drawn against: the first its statistics rank
    (`related_inputs`, by |Spearman rho|) that is a cause, not a run's seed (`_NOT_DRIVERS`:
    a seed only names a run's draws, its rank against a value is chance); the seed where
    nothing else is ranked; None where nothing is."""
    causes = [r for r in related if r["input"] not in _NOT_DRIVERS]
    return (causes or list(related) or [None])[0]


def categorical_inputs(cols: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The sweep's inputs that are lists of names or switches (`input.navigation.fixes`), by
    column, from the sweep's columns (`sim.study.sweep.stats.columns`); constant ones left
    out (they colour nothing)."""
    return {
        name: values
        for name, values in cols.items()
        if name.startswith("input.")
        and values.dtype.kind in _CATEGORICAL_KINDS
        and len(set(values.tolist())) > 1
    }


def failure_rates(category: np.ndarray, passed: np.ndarray) -> dict[str, float]:
    """The fraction of failing runs for each value of a list input, by value in sorted order
    (a switch's as "false" / "true"): the same order whatever order the runs were drawn in."""
    shown = np.array([_category_name(v) for v in category.tolist()], dtype=object)
    return {v: float(np.mean(~passed[shown == v])) for v in sorted(set(shown.tolist()))}


def colouring_input(
    categories: dict[str, np.ndarray], passed: np.ndarray
) -> tuple[str, np.ndarray] | None:
    """(column, values) of the list input that tells a check's failures apart best: the one
    whose values' failure rates (`failure_rates`) differ most, the first by name on a tie;
    None without one, or where no value's rate differs from another's."""
    best: tuple[float, str] | None = None
    for name in sorted(categories):
        rates = failure_rates(categories[name], passed).values()
        spread = max(rates) - min(rates)
        if spread > 0.0 and (best is None or spread > best[0]):
            best = (spread, name)
    return None if best is None else (best[1], categories[best[1]])


def _category_name(value: object) -> str:
    if isinstance(value, bool | np.bool_):
        return "true" if value else "false"
    return str(value)


def check_scatter(
    x: np.ndarray,
    y: np.ndarray,
    passed: np.ndarray,
    *,
    xlabel: str,
    ylabel: str,
    title: str,
    bounds: Sequence[float],
    path: Path,
    check: PaperCheck | None = None,
    colour_by: tuple[str, np.ndarray] | None = None,
) -> Path:
    """A check's value against one input, passing runs blue and failing ones red (or, with
    `colour_by`, coloured by a list input's value), with the check's bound(s) as dashed
    lines (`check_scatter_figure`), written to `path`."""
    fig = check_scatter_figure(
        x,
        y,
        passed,
        xlabel=xlabel,
        ylabel=ylabel,
        title=title,
        bounds=bounds,
        check=check,
        colour_by=colour_by,
    )
    return _save(fig, path)


def check_scatter_figure(
    x: np.ndarray,
    y: np.ndarray,
    passed: np.ndarray,
    *,
    xlabel: str,
    ylabel: str,
    title: str,
    bounds: Sequence[float],
    check: PaperCheck | None = None,
    colour_by: tuple[str, np.ndarray] | None = None,
) -> Figure:
    """The scatter's figure. Labels that are sweep names (`input.<name>`, a check's id with
    " (measured)") become readable names with units (`axis_label`); with the paper check
    `check`, the value's label is the check's (`check_label`). With `colour_by` (an input
    column's name and values: a list of names or switches, `colouring_input`), each value of
    it has its colour, passing runs dots and failing ones crosses, the legend counting each
    value's runs that pass and fail."""
    fig = _figure(6.0, 4.5)
    ax = fig.subplots()
    keep = np.isfinite(x) & np.isfinite(y)
    ok = keep & passed
    bad = keep & ~passed
    # Values near the largest float are drawn in a unit of a power of ten (`plot_unit`).
    xu, yu = plot_unit(x[keep]), plot_unit(y[keep], np.asarray(bounds, dtype=float))
    x, y = x / xu, y / yu
    if colour_by is None:
        ax.scatter(x[ok], y[ok], s=14, color="tab:blue", label=f"pass ({int(ok.sum())})")
        ax.scatter(
            x[bad], y[bad], s=14, color="tab:red", marker="x", label=f"fail ({int(bad.sum())})"
        )
    else:
        category = colour_by[1]
        shown = np.array([_category_name(v) for v in category.tolist()], dtype=object)
        for i, value in enumerate(sorted(set(shown.tolist()))):
            color = _CATEGORY_COLORS[i % len(_CATEGORY_COLORS)]
            sel = shown == value
            n_ok, n_bad = int((ok & sel).sum()), int((bad & sel).sum())
            ax.scatter(x[ok & sel], y[ok & sel], s=14, color=color, label=f"{value}: pass ({n_ok})")
            ax.scatter(
                x[bad & sel],
                y[bad & sel],
                s=18,
                color=color,
                marker="x",
                label=f"{value}: fail ({n_bad})",
            )
    for b in bounds:
        ax.axhline(b / yu, color="k", linestyle="--", linewidth=0.8)
    ax.set_xlabel(_in_unit(axis_label(xlabel), xu))
    if check is not None:
        ax.set_ylabel(_in_unit(check_label(check.id, check), yu))
    else:
        ax.set_ylabel(_in_unit(axis_label(ylabel), yu))
    legend_title = None if colour_by is None else axis_label(colour_by[0])
    ax.legend(fontsize=8, title=legend_title, title_fontsize=8)
    fit_title(fig, ax, title, fontsize=9)
    return fig


def convergence(
    evaluations: Sequence[int],
    best: Sequence[float],
    median: Sequence[float],
    *,
    title: str,
    path: Path,
) -> Path:
    """A tuner's progress (`convergence_figure`), written to `path`."""
    return _save(convergence_figure(evaluations, best, median, title=title), path)


def convergence_figure(
    evaluations: Sequence[int],
    best: Sequence[float],
    median: Sequence[float],
    *,
    title: str,
) -> Figure:
    """A tuner's progress: the best smallest normalised margin so far and each generation's
    median, against simulations run; 0 is the pass line; the title wrapped to fit."""
    fig = _figure(6.0, 4.0)
    ax = fig.subplots()
    ax.plot(evaluations, best, marker="o", label="best so far")
    ax.plot(evaluations, median, marker=".", linestyle=":", label="generation median")
    ax.axhline(0.0, color="tab:red", linestyle="--", linewidth=0.8, label="pass")
    ax.set_xlabel("simulations")
    ax.set_ylabel("smallest normalised margin")
    ax.legend(fontsize=8)
    fit_title(fig, ax, title, fontsize=9)
    return fig
