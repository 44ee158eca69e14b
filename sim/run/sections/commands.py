"""`[[commands]]`: the speed (or position), depth and heading schedule a controller follows
(sim/run/commands.py)."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Protocol

from pydantic import Field

from sim.errors import InputError
from sim.run.sections.base import (
    TIME_SLACK_S,
    Finite,
    NonNegative,
    Position,
    Positive,
    Section,
    Table,
    check_in_water,
    check_on_grid,
)
from sim.run.sections.controller import ControllerSection
from sim.run.sections.run import RunSection
from sim.world.tank import Tank


class CommandEntry(Table):
    """From t_s on: any of speed, depth and heading, or for a vehicle that holds a position
    (a dynamic-positioning controller) the position x_m, y_m (NED, m) in place of the speed;
    a ramp makes the change linear."""

    t_s: NonNegative
    speed_mps: Positive | None = None
    depth_m: Position | None = None
    heading_deg: Finite | None = Field(default=None, ge=-360.0, le=360.0)
    x_m: Position | None = None
    y_m: Position | None = None
    ramp_s: NonNegative = 0.0


# The controller types that hold a position (told x_m, y_m); the others are told a speed. A
# user's Python controller is told whichever its scenario gives.
POSITION_CONTROLLERS = ("dp_pid", "fossen_lq")
_SPEED_KEYS = ("speed_mps", "depth_m", "heading_deg")
_POSITION_KEYS = ("x_m", "y_m", "depth_m", "heading_deg")


class Reads(Protocol):
    """What `check` reads of the scenario (sim/run/scenario.py::Scenario, which composes the
    sections and so is not imported here)."""

    commands: list[CommandEntry]
    controller: ControllerSection | None
    run: RunSection


def _check_kind(sc: Reads, path: Path) -> None:
    """Speed commands or position commands, never both, and the kind the controller holds."""
    positions = any(c.x_m is not None or c.y_m is not None for c in sc.commands)
    speeds = any(c.speed_mps is not None for c in sc.commands)
    assert sc.controller is not None
    kind = sc.controller.type
    for i, c in enumerate(sc.commands):
        if positions and c.speed_mps is not None:
            raise InputError(
                path, f"commands[{i}].speed_mps", "a schedule of positions (x_m, y_m) has no speed"
            )
        if kind not in POSITION_CONTROLLERS and kind != "python" and positions:
            key = "x_m" if c.x_m is not None else "y_m"
            if c.x_m is not None or c.y_m is not None:
                raise InputError(
                    path,
                    f"commands[{i}].{key}",
                    f'controller type "{kind}" is told a speed, not a position',
                )
    if kind in POSITION_CONTROLLERS and speeds:
        i = next(i for i, c in enumerate(sc.commands) if c.speed_mps is not None)
        raise InputError(
            path,
            f"commands[{i}].speed_mps",
            f'controller type "{kind}" holds a position: give x_m and y_m',
        )


def check(sc: Reads, path: Path, tank: Tank) -> None:
    """A controller's schedule: a first command at 0 that sets depth, heading and the speed
    (or the position x_m, y_m, for a controller that holds one), increasing times on the
    control grid within the run, depths in the water and positions inside the basin. (An
    open-loop schedule takes none: `sim.run.sections.open_loop.check`.)"""
    if sc.controller is None:
        return
    if not sc.commands:
        raise InputError(path, "commands", "missing: a [controller] needs [[commands]]")
    first = sc.commands[0]
    if first.t_s != 0.0:
        raise InputError(path, "commands[0].t_s", "the first command must start at 0")
    _check_kind(sc, path)
    positions = sc.controller.type in POSITION_CONTROLLERS or any(
        c.x_m is not None or c.y_m is not None for c in sc.commands
    )
    needed = _POSITION_KEYS if positions else _SPEED_KEYS
    for key in needed:
        if getattr(first, key) is None:
            what = "x_m, y_m, depth_m and heading_deg" if positions else "all three"
            raise InputError(path, f"commands[0].{key}", f"missing: the first command sets {what}")
    for i, c in enumerate(sc.commands):
        if i and not c.t_s > sc.commands[i - 1].t_s:
            raise InputError(path, f"commands[{i}].t_s", "command times must increase")
        if c.t_s > sc.run.duration_s + TIME_SLACK_S:
            raise InputError(path, f"commands[{i}].t_s", "is after the run ends")
        check_on_grid(c.t_s, sc.run.control_dt_s, path, f"commands[{i}].t_s", "run.control_dt_s")
        if c.depth_m is not None:
            check_in_water(c.depth_m, tank, path, f"commands[{i}].depth_m")
        if tank.is_basin:
            for key, value, lo, hi in (
                ("x_m", c.x_m, tank.north_min_m, tank.north_max_m),
                ("y_m", c.y_m, tank.east_min_m, tank.east_max_m),
            ):
                if value is not None and not lo < value < hi:
                    raise InputError(
                        path,
                        f"commands[{i}].{key}",
                        f"{value:g} m is outside the basin ({key[0]} in [{lo:g}, {hi:g}] m)",
                    )


def past_end(
    own: Any, merged: Any, duration_s: float, where: str, name: str = "commands"
) -> tuple[Any, list[str]]:
    """The inherited commands (the variant gives none of its own) after a shortened run's end
    are left out, each said; the first, at 0, always stays."""
    if own is not None or not isinstance(merged, list):
        return merged, []
    end = duration_s + TIME_SLACK_S
    keep, dropped = [], []
    for i, cmd in enumerate(merged):
        t = cmd.get("t_s") if isinstance(cmd, dict) else None
        if i and isinstance(t, int | float) and t > end:
            dropped.append(f"commands[{i}] (from {where}) at t = {t:g} s: after the run's end")
        else:
            keep.append(cmd)
    return keep, dropped


SECTION = Section("commands", list[CommandEntry], [], check=check, past_end=past_end)
