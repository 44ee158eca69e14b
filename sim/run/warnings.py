"""What went wrong in a run that completed: `run_warnings(result)`, from the `RunResult` alone.

A run that completes exits 0 (`auvsim check` is the judge), but it says what happened: the
printed summary and `summary.json`'s `warnings` list, in this order,

- `contact`: one per contact episode (not one per physics step): the hull touching the
  basin's walls or floor, with contacts less than `CONTACT_EPISODE_GAP_S` apart counted as one
  episode (a hull held against a wall "chatters": hundreds of contacts at zero approach speed);
- `margin`: one per `[checks]` margin the run broke (the clearance report's violations);
- `saturation`: how long each propeller sat at n_min or n_max, and all of them together
  (`all_four_s` and its like for DUSAUV's four: the count named as a word, `count_word`); for
  a vehicle of named actuators (fins and propellers: the REMUS 100) each actuator by its
  column with its limits in its unit (a fin's in degrees and radians, `actuator_range_text`),
  and `actuators`: per actuator its column, unit, limits and time at them;
- `waypoint`: one per waypoint the guidance did not reach, with the closest approach;
- `paper_check`: one per `[[paper_checks]]` statement that failed;
- then what the features' own records warn of (`RunResult.records`, in their order), such
  as `disturbance`: a `[[disturbances]]` window the run stopped inside;
- `mujoco`: one per message MuJoCo gave while it stepped the vehicle (a state it found
  unstable, ...), which it would otherwise print and write to MUJOCO_LOG.TXT;
- `diverged`: the run stopped early, its physics diverged;
- `failed`: the run stopped early, its controller failed (sim/run/user_controller.py).

Each warning is a dict: `kind`, a one-line `message` (every value with its unit), `t_s` (when
it began, or None) and `position_m` (NED, where it happened, or None), then the values of its
kind, each key with its unit's suffix (`_s`, `_m`, `_mps`, `_frac` for a fraction of the run;
counts are `count`). Pure: the same result gives the same list.
"""

from __future__ import annotations

import functools
import math
from typing import Any

import numpy as np

from sim.errors import InputError
from sim.events import Contact, ContactEnd
from sim.run.paper_checks import describe, longest_run, saturation_mask
from sim.run.records import rounded as _r
from sim.run.records import warning as _warning
from sim.run.result import RunResult
from sim.run.scenario import Scenario
from sim.run.vehicle_files import vehicle_files
from sim.world.tank import BASIN_GEOMS
from sim.world.vehicle_description import vehicle_warnings

# Contacts closer together than this (s, from one contact's end to the next one's start)
# belong to one episode: a hull held against a wall leaves and touches it again every few
# physics steps, and a bounce comes back within a second or so.
CONTACT_EPISODE_GAP_S = 1.0
KINDS = (
    "vehicle",
    "contact",
    "margin",
    "saturation",
    "waypoint",
    "paper_check",
    "mujoco",
    "diverged",
    "failed",
)


def _place(p: Any) -> str:
    x, y, z = p
    return f"(x {x:.2f}, y {y:.2f}, Z {z:.2f}) m"


def _plural(n: int, word: str) -> str:
    return f"{n} {word}" + ("" if n == 1 else "s")


def contact_episodes(result: RunResult) -> list[dict[str, Any]]:
    """The run's contact events grouped into episodes, one warning each."""
    end_of_run = float(result.column("t")[-1])
    episodes: list[dict[str, Any]] = []
    current: dict[str, Any] | None = None
    touching: set[str] = set()
    last_end = -math.inf
    for e in result.events:
        if isinstance(e, Contact):
            t = float(e.t_s)
            if current is None or (not touching and t - last_end > CONTACT_EPISODE_GAP_S):
                current = {
                    "start": t,
                    "end": None,
                    "position": list(e.position),
                    "vehicle_position": list(e.vehicle_position),
                    "geoms": [],
                    "count": 0,
                    "speed": 0.0,
                    "penetration": 0.0,
                }
                episodes.append(current)
            touching.add(e.geom)
            if e.geom not in current["geoms"]:
                current["geoms"].append(e.geom)
            current["count"] += 1
            current["speed"] = max(current["speed"], float(e.approach_speed_mps))
        elif isinstance(e, ContactEnd) and current is not None:
            touching.discard(e.geom)
            last_end = float(e.t_s)
            current["end"] = last_end
            current["penetration"] = max(current["penetration"], float(e.max_penetration_m))
    out = []
    for i, ep in enumerate(episodes):
        still = i == len(episodes) - 1 and bool(touching)
        end = end_of_run if still or ep["end"] is None else ep["end"]
        names = " and ".join(f"the {BASIN_GEOMS.get(g, g)}" for g in ep["geoms"])
        until = "until the end of the run" if still else f"to t = {end:.2f} s"
        message = (
            f"contact: {_plural(ep['count'], 'contact')} with {names} from t = "
            f"{ep['start']:.2f} s {until} ({end - ep['start']:.2f} s), first at "
            f"{_place(ep['position'])}; approach speed up to {ep['speed']:.3f} m/s, "
            f"penetration up to {ep['penetration'] * 1000:.1f} mm"
        )
        out.append(
            _warning(
                "contact",
                message,
                ep["start"],
                ep["position"],
                end_s=_r(end),
                duration_s=_r(end - ep["start"]),
                count=ep["count"],
                geoms=list(ep["geoms"]),
                vehicle_position_m=ep["vehicle_position"],
                max_approach_speed_mps=_r(ep["speed"]),
                max_penetration_m=_r(ep["penetration"]),
                in_contact_at_end=still,
            )
        )
    return out


def margin_violations(result: RunResult) -> list[dict[str, Any]]:
    """One warning per `[checks]` margin the run broke."""
    out = []
    for c in result.clearance.clearances:
        if c.ok:
            continue
        assert c.margin_m is not None
        short = c.margin_m - c.min_m
        since = "" if c.first_below_s is None else f" (below it from t = {c.first_below_s:.2f} s)"
        message = (
            f"margin: {c.geom} ({c.label}) clearance {c.min_m:+.3f} m at t = {c.t_s:.2f} s, "
            f"hull point {_place(c.hull_point)}, is {short:.3f} m short of the "
            f"{c.margin_m:g} m margin{since}"
        )
        out.append(
            _warning(
                "margin",
                message,
                c.first_below_s if c.first_below_s is not None else c.t_s,
                c.hull_point,
                geom=c.geom,
                label=c.label,
                min_m=_r(c.min_m),
                min_t_s=_r(c.t_s),
                margin_m=c.margin_m,
                shortfall_m=_r(short),
                first_below_s=_r(c.first_below_s),
            )
        )
    return out


# The thruster counts a warning names in words ("all four together", `all_four_s`); a larger
# count is written in digits.
_COUNT_WORDS = (
    "zero",
    "one",
    "two",
    "three",
    "four",
    "five",
    "six",
    "seven",
    "eight",
    "nine",
    "ten",
    "eleven",
    "twelve",
)


def count_word(count: int) -> str:
    """`count` in words up to twelve ("four"), in digits above ("16")."""
    return _COUNT_WORDS[count] if 0 <= count < len(_COUNT_WORDS) else str(count)


# How a named actuator's value is said, by its unit: a fin's angle in degrees (as the figures
# show it) with the radians it is logged in; anything else in its own unit.
_SAID_IN_DEGREES = frozenset({"rad"})


def actuator_value_text(value: float, unit: str) -> str:
    """A named actuator's value in words: `15 deg (0.2618 rad)`, `25.42 rev/s`."""
    if unit in _SAID_IN_DEGREES:
        return f"{math.degrees(value):.4g} deg ({value:.4g} {unit})"
    return f"{value:.4g} {unit}"


def actuator_range_text(lo: float, hi: float, unit: str) -> str:
    """A named actuator's limits in words: `±15 deg (±0.2618 rad)` where they are symmetric,
    else `-10 .. 15 deg (-0.1745 .. 0.2618 rad)`."""
    if lo == -hi:
        if unit in _SAID_IN_DEGREES:
            return f"±{math.degrees(hi):.4g} deg (±{hi:.4g} {unit})"
        return f"±{hi:.4g} {unit}"
    if unit in _SAID_IN_DEGREES:
        return f"{math.degrees(lo):.4g} .. {math.degrees(hi):.4g} deg ({lo:.4g} .. {hi:.4g} {unit})"
    return f"{lo:.4g} .. {hi:.4g} {unit}"


def actuator_kinds(result: RunResult) -> str:
    """What a vehicle of named actuators has, in the model's order: `fins/propeller`."""
    v = result.vehicle
    counts = (
        ("thruster", len(v.thrusters)),
        ("fin", len(v.fins)),
        ("propeller", len(v.propellers)),
    )
    return "/".join(word + ("" if n == 1 else "s") for word, n in counts if n)


def saturation(result: RunResult) -> list[dict[str, Any]]:
    """How long each propeller sat at a limit, and all of them together (one warning, if any
    did): its keys `all_<K>_s` and the like, K the vehicle's thrusters in words (`count_word`).
    A vehicle of named actuators is said actuator by actuator: a fin is saturated where its
    logged angle is at its angle limit, a propeller where its speed is at its speed limit
    (`saturation_mask`), each named by its column with its limits in its unit.

    A sample's propeller speeds hold for one control period; the last sample, at the end of
    the run, holds for none."""
    t = result.column("t")
    if t.size < 2:
        return []
    mask = saturation_mask(result)[:-1]
    dt = result.scenario.run.control_dt_s
    duration = float(t[-1] - t[0])
    per = mask.sum(axis=0) * dt
    if not per.any():
        return []
    every = mask.all(axis=1)
    together_s = float(every.sum() * dt)
    longest, longest_from = longest_run(t[:-1], every)
    first = int(np.flatnonzero(mask.any(axis=1))[0])
    pos = [float(result.column(c)[first]) for c in ("x", "y", "z")]
    names = result.actuator_columns
    lo, hi = result.thruster_limits()
    units = result.actuator_units
    named = result.named_actuators
    # Named actuators each with their limits in their unit: a fin's angle, a propeller's speed.
    where = (
        [f" at {actuator_range_text(lo[i], hi[i], units[i])}" for i in range(len(names))]
        if named
        else [""] * len(names)
    )
    each = ", ".join(
        f"{names[i]}{where[i]} {per[i]:.1f} s ({100 * per[i] / duration:.0f}%)"
        for i in range(mask.shape[1])
    )
    word = count_word(mask.shape[1])
    together = f"all {word} together {together_s:.1f} s ({100 * together_s / duration:.0f}%)"
    if together_s > 0:
        together += f", longest {longest:.1f} s from t = {longest_from:.1f} s"
    extra: dict[str, Any] = {}
    if named:
        limits = f"{actuator_kinds(result)} at their limits"
        extra["actuators"] = [
            {
                "column": names[i],
                "unit": units[i],
                "min": float(lo[i]),
                "max": float(hi[i]),
                "saturated_s": _r(per[i]),
                "saturated_frac": _r(per[i] / duration),
            }
            for i in range(len(names))
        ]
    elif result.told_thrust:
        limits = f"thrusters at their thrust limits ({lo.min():.4g} .. {hi.max():.4g} N)"
    else:
        limits = f"propellers at n_min = {lo[0]:g} or n_max = {hi[0]:g} rev/s"
    message = (
        f"saturation: {limits} "
        f"over the {duration:g} s run: {each}; {together}; first at t = {float(t[first]):.1f} s"
    )
    return [
        _warning(
            "saturation",
            message,
            float(t[first]),
            pos,
            saturated_s=[_r(x) for x in per],
            saturated_frac=[_r(x / duration) for x in per],
            **{
                f"all_{word}_s": _r(together_s),
                f"all_{word}_frac": _r(together_s / duration),
                f"all_{word}_longest_s": _r(longest),
                f"all_{word}_longest_from_s": None if longest == 0 else _r(longest_from),
            },
            run_s=_r(duration),
            **extra,
        )
    ]


def waypoints_missed(result: RunResult) -> list[dict[str, Any]]:
    """One warning per waypoint the guidance did not reach, with the closest approach."""
    if result.guidance is None:
        return []
    t = result.column("t")
    x, y, z = (result.column(c) for c in ("x", "y", "z"))
    radius = result.scenario.guidance.acceptance_radius_m if result.scenario.guidance else None
    out = []
    for wp in result.guidance.waypoints:
        if wp.reached_s is not None:
            continue
        dist = np.hypot(x - wp.x_m, y - wp.y_m)
        k = int(np.argmin(dist))
        place = f"(x {wp.x_m:.2f}, y {wp.y_m:.2f}) m"
        message = (
            f"waypoint: waypoint {wp.index} at {place} not reached; closest "
            f"{dist[k]:.2f} m at t = {t[k]:.2f} s (acceptance radius {radius:g} m)"
        )
        out.append(
            _warning(
                "waypoint",
                message,
                None,
                [wp.x_m, wp.y_m, wp.depth_m if wp.depth_m is not None else z[k]],
                index=wp.index,
                closest_m=_r(dist[k]),
                closest_t_s=_r(t[k]),
                acceptance_radius_m=radius,
            )
        )
    return out


def paper_checks_failed(result: RunResult) -> list[dict[str, Any]]:
    """One warning per failed `[[paper_checks]]` statement."""
    out = []
    for chk in result.paper_checks or []:
        if chk["pass"]:
            continue
        values = {k: chk[k] for k in ("id", "measured", "unit")}
        out.append(
            _warning("paper_check", f"paper_check: {describe(chk)}", chk.get("t_s"), None, **values)
        )
    return out


def diverged(result: RunResult) -> list[dict[str, Any]]:
    if not result.partial:
        return []
    t = float(result.column("t")[-1])
    pos = [float(result.column(c)[-1]) for c in ("x", "y", "z")]
    kind = "diverged" if result.status == "diverged" else "failed"
    return [
        _warning(
            kind,
            f"{kind}: the run stopped after t = {t:.2f} s: {result.message}",
            t,
            pos,
            status=result.status,
        )
    ]


def mujoco_messages(result: RunResult) -> list[dict[str, Any]]:
    """One warning per message MuJoCo gave while it stepped the vehicle."""
    return [
        _warning("mujoco", f"mujoco: {' '.join(m.split())}", None, None)
        for m in result.mujoco_warnings
    ]


@functools.lru_cache(maxsize=64)
def _vehicle_warnings(data: str, stamp: int) -> tuple[dict[str, Any], ...]:
    """sim/world/vehicle_sanity.py's warnings of a vehicle file, once per version of it (a
    sweep's runs share their vehicle)."""
    try:
        return tuple(vehicle_warnings(data))
    except InputError:  # a file describe cannot read as a whole (the run read what it needs)
        return ()


def vehicle_sanity(result: RunResult) -> list[dict[str, Any]]:
    """The vehicle's sanity warnings (a hull whose volume misses m / rho, an actuator site the
    force law does not use: sim/world/vehicle_sanity.py), kind `vehicle_<what>`: none for the
    shipped vehicles, so their runs' summaries carry none."""
    return scenario_vehicle_sanity(result.scenario)


def scenario_vehicle_sanity(scenario: Scenario) -> list[dict[str, Any]]:
    """`vehicle_sanity` of a scenario's vehicle, run or not (`auvsim check`, static too)."""
    data = vehicle_files(scenario).data
    try:
        stamp = data.stat().st_mtime_ns
    except OSError:
        return []
    return [dict(w) for w in _vehicle_warnings(str(data), stamp)]


def run_warnings(result: RunResult) -> list[dict[str, Any]]:
    """Every warning of a run, in the order of `KINDS`, each kind's by time."""
    return [
        *vehicle_sanity(result),
        *contact_episodes(result),
        *margin_violations(result),
        *saturation(result),
        *waypoints_missed(result),
        *paper_checks_failed(result),
        *(w for record in result.records.values() for w in record.warnings()),
        *mujoco_messages(result),
        *diverged(result),
    ]


def completed_line(result: RunResult, warnings: list[dict[str, Any]]) -> str:
    """The last line `auvsim run` prints."""
    n = _plural(len(warnings), "warning")
    return f"completed with {n}" if not result.partial else f"stopped early with {n}"
