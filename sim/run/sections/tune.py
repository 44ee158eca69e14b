"""`[tune]`: what `auvsim tune` searches of a user's Python controller (`[controller] type =
"python"`, sim/run/user_controller.py): `[tune.params]` gives, for each `[controller.params]`
number searched, its bounds and the scale it is searched on (sim/study/tune.py). A run
(`auvsim run`, `check`, `sweep`, the environment) does not read it."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Any, Literal, Protocol

from pydantic import BeforeValidator, Field

from sim.errors import InputError
from sim.run.sections.base import Finite, Section, Table
from sim.run.sections.controller import ControllerSection
from sim.world.tank import Tank

# How many of a controller's params one search may cover (decision: differential evolution's
# population grows with them, 2 per param, and past a few dozen a budget of simulations
# cannot cover the space; a bound that stops a typo at the schema).
MAX_TUNED_PARAMS = 32
_KEY = "tune.params"


def _as_table(value: Any) -> Any:
    """`[low, high]` is short for `{ low = low, high = high }` (the log scale)."""
    if isinstance(value, list) and len(value) == 2:
        return {"low": value[0], "high": value[1]}
    # A table with neither bound is not the long form misspelt by one key but something else
    # (hypothesis found { value = [1.0] }): named as the param, with both forms.
    if not isinstance(value, dict | TuneBound) or (
        isinstance(value, dict) and not {"low", "high"} & set(value)
    ):
        raise ValueError("must be [low, high] or { low = ..., high = ..., scale = ... }")
    return value


class TuneBound(Table):
    """One param's search range: `low` < `high`, finite, and the `scale` it is searched on:
    "log" (the default, as Q, R and the PID's gains are searched: log10 of the value, equal
    room per decade; needs `low` > 0) or "linear" (any sign)."""

    low: Finite
    high: Finite
    scale: Literal["log", "linear"] = "log"


Bound = Annotated[TuneBound, BeforeValidator(_as_table)]


class TuneSection(Table):
    """What `auvsim tune` searches of a Python controller: `params`, each a key of
    `[controller.params]` (a number there: its start, the search's first member) with its
    bounds, `[low, high]` or `{ low, high, scale }`."""

    params: dict[str, Bound] = Field(min_length=1, max_length=MAX_TUNED_PARAMS)


class Reads(Protocol):
    """What `check` reads of the scenario (sim/run/scenario.py::Scenario)."""

    controller: ControllerSection | None
    tune: TuneSection | None


def is_number(value: Any) -> bool:
    """A TOML number that can start a search: an int or a finite float, not a bool."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        return False
    return math.isfinite(value)


def check(sc: Reads, path: Path, tank: Tank) -> None:
    """`[tune]` with a Python controller only; each param's bounds ordered (positive on the
    log scale), and the param a number of `[controller.params]` within them."""
    t = sc.tune
    if t is None:
        return
    c = sc.controller
    if c is None or c.type != "python":
        raise InputError(
            path,
            _KEY,
            "applies to [controller] type = \"python\" only (the LQ's, the PID's and the "
            "autopilot's searches take their bounds from --decades)",
        )
    for name, b in t.params.items():
        key = f"{_KEY}.{name}"
        if not b.low < b.high:
            raise InputError(path, key, f"low ({b.low:g}) must be below high ({b.high:g})")
        if b.scale == "log" and not b.low > 0.0:
            raise InputError(
                path, f"{key}.low", f'{b.low:g}: scale = "log" needs low > 0 (or scale = "linear")'
            )
        if name not in c.params:
            raise InputError(
                path,
                key,
                f"is not a key of [controller.params] (it has: {', '.join(c.params) or 'none'})",
            )
        start = c.params[name]
        if not is_number(start):
            raise InputError(
                path,
                f"controller.params.{name}",
                f"{start!r} is not a number: [tune.params] searches numbers only",
            )
        if not b.low <= start <= b.high:
            raise InputError(
                path,
                key,
                f"the start {start:g} ([controller.params]) is outside [{b.low:g}, {b.high:g}]",
            )


SECTION = Section("tune", TuneSection | None, None, check=check)
