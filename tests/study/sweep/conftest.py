"""What the sweep tests share: sweep files written into a test's folder and their plans."""

from __future__ import annotations

from pathlib import Path

from sim.api import sweep_plan
from sim.study.sweep.plan import SweepPlan


def write(folder: Path, name: str, text: str) -> Path:
    path = folder / name
    path.write_text(text, encoding="utf-8")
    return path


def plan_of(folder: Path, text: str) -> SweepPlan:
    """The plan of the sweep file `text`, written as `folder/plan.toml`."""
    return sweep_plan(write(folder, "plan.toml", text))


def sampling(method: str, n: int | None, axes: str, extra: str = "") -> str:
    """A sweep over `short.toml` (the `sweep_dir` fixture's base) sampled by `method`."""
    size = "" if n is None else f"n = {n}\n"
    return (
        f'schema = "auvsim.sweep/1"\nbase = "short.toml"\n'
        f'[sampling]\nmethod = "{method}"\n{size}seed = 7\n{extra}\n{axes}'
    )
