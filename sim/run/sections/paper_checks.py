"""`[[paper_checks]]`: statements of the paper checked on the run (sim/run/paper_checks.py
judges them); `[[statements]]`, a scenario's own statements of the same kind."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal, Protocol

from pydantic import Field, model_validator

from sim.errors import InputError
from sim.run.sections.base import TIME_SLACK_S, Finite, NonNegative, Positive, Section, Table
from sim.run.sections.run import RunSection
from sim.world.tank import Tank

Signal = Literal["speed", "depth", "heading", "roll", "pitch", "position"]


class PaperCheck(Table):
    """One statement of the paper checked on the run (sim/run/paper_checks.py)."""

    id: str = Field(pattern=r"^[a-z0-9_]+$")
    statement: str = Field(min_length=1)
    kind: Literal["max_error", "error_at", "min_in_window", "mean_in_window", "all_saturated"]
    signal: Signal | None = None
    window_s: tuple[NonNegative, NonNegative] | None = None
    t_s: NonNegative | None = None
    limit: Positive | None = None
    range: tuple[Finite, Finite] | None = None
    target: Finite | None = None
    min_duration_s: NonNegative | None = None

    @model_validator(mode="after")
    def _complete(self) -> PaperCheck:
        need = {
            "max_error": ("signal", "window_s", "limit"),
            "error_at": ("signal", "t_s", "limit"),
            "min_in_window": ("signal", "window_s", "range"),
            "mean_in_window": ("signal", "window_s", "target", "limit"),
            "all_saturated": ("window_s", "min_duration_s"),
        }[self.kind]
        for key in need:
            if getattr(self, key) is None:
                raise ValueError(f"kind '{self.kind}' needs '{key}'")
        if self.window_s is not None and not self.window_s[0] < self.window_s[1]:
            raise ValueError("window_s must be [start, end] with start < end")
        return self


class Reads(Protocol):
    """What `check` reads of the scenario (sim/run/scenario.py::Scenario, which composes the
    sections and so is not imported here)."""

    paper_checks: list[PaperCheck]
    run: RunSection


def check(sc: Reads, path: Path, tank: Tank) -> None:
    """Every statement's times within the run."""
    for i, chk in enumerate(sc.paper_checks):
        times = list(chk.window_s or ()) + ([chk.t_s] if chk.t_s is not None else [])
        if any(t > sc.run.duration_s + TIME_SLACK_S for t in times):
            raise InputError(path, f"paper_checks[{i}]", "refers to a time after the run ends")


def past_end(
    own: Any, merged: Any, duration_s: float, where: str, name: str = "paper_checks"
) -> tuple[Any, list[str]]:
    """The inherited statements (the variant gives none of its own) that look past a
    shortened run's end are left out, each said by the name its file gives it (a paper
    check, or a statement where the file says [[statements]])."""
    what = "statement" if name == "statements" else "paper check"
    if own is not None or not isinstance(merged, list):
        return merged, []
    end = duration_s + TIME_SLACK_S
    keep, dropped = [], []
    for chk in merged:
        times = []
        if isinstance(chk, dict):
            times = [t for t in (*(chk.get("window_s") or ()), chk.get("t_s")) if t is not None]
        if any(isinstance(t, int | float) and t > end for t in times):
            dropped.append(
                f"{what} {chk.get('id')!r} (from {where}): it looks past the run's "
                f"end at {duration_s:g} s"
            )
        else:
            keep.append(chk)
    return keep, dropped


# A scenario the paper says nothing of states its own expectations as `[[statements]]`: the
# same schema, judged alike, reported under the name the file gave.
SECTION = Section(
    "paper_checks", list[PaperCheck], [], check=check, past_end=past_end, alias="statements"
)
