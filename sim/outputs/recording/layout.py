"""The recording's layout: its entity paths, the series it plots, its looks, and the default
blueprint (the 3-D views beside the time series), as docs/visualization.md describes them.

The 3-D scene is in the paper's frames and SI units, like every data file of the project
(docs/frames.md): NED in metres (its `ViewCoordinates` say z is down, so depth is down in the
viewer), the vehicle's frame FRD. The time series are what a reader wants to see: heading,
roll and pitch in degrees (heading from north in [0, 360)), depth as -z so that it points down;
the data files stay in radians.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Iterable
from typing import TYPE_CHECKING, Any

import numpy as np

from sim.run.result import RunResult
from sim.world.tank import is_basin
from sim.world.vehicle_model import Shape, VehicleGeometry

if TYPE_CHECKING:
    import rerun.blueprint as rrb

TIMELINE = "sim_time"
RRD_NAME = "recording.rrd"
APP_PREFIX = "auvsim"

# --- entity paths (docs/visualization.md) ---------------------------------------------------
WORLD = "/world"
BASIN = "/world/basin"
SURFACE = "/world/water_surface"
FOLLOW_VIEW_NAME = "following the hull"
VEHICLE = "/world/vehicle"
HULL = "/world/vehicle/hull"
SHROUDS = "/world/vehicle/shrouds"
THRUSTERS = "/world/vehicle/thrusters"
TRAIL = "/world/trail"
CURRENT = "/world/current"
WORLD_EVENTS = "/world/events"
EVENTS = "/events"
SERIES = "/series"

# Series: (entity, trajectory column, legend name). Values are the trajectory.csv columns as
# they are (SI units), except the angles, which are logged in degrees (`SERIES_IN_DEGREES`;
# heading from north, in [0, 360)). Legend names are short: the plot's title has the units.
SIGNAL_SERIES: tuple[tuple[str, str, str], ...] = (
    ("/series/speed/u", "u", "u"),
    ("/series/speed/u_cmd", "u_cmd", "command"),
    ("/series/speed/u_r", "u_r", "u_r"),  # through the water: with a current only
    ("/series/depth/z", "z", "−z"),
    ("/series/depth/z_cmd", "z_cmd", "command"),
    ("/series/heading/psi", "psi", "ψ"),
    ("/series/heading/psi_cmd", "psi_cmd", "command"),
    *((f"/series/propellers/n{i}", f"n{i}", f"n{i}") for i in range(1, 5)),
    *((f"/series/lq/uT{i}", f"uT{i}", f"uT{i}") for i in range(1, 5)),
    ("/series/attitude/phi", "phi", "roll φ"),
    ("/series/attitude/theta", "theta", "pitch θ"),
    # The Kalman filter's estimates beside the truth (an LQG run only, controllers/servo.py).
    ("/series/speed/u_hat", "u_hat", "û"),
    ("/series/depth/z_hat", "z_hat", "−ẑ"),
    ("/series/heading/psi_hat", "psi_hat", "ψ̂"),
    ("/series/attitude/theta_hat", "theta_hat", "pitch θ̂"),
)
SERIES_IN_DEGREES = frozenset({"psi", "psi_cmd", "psi_hat", "phi", "theta", "theta_hat"})
HEADINGS = frozenset({"psi", "psi_cmd", "psi_hat"})
# Rerun's plots cannot turn an axis over: depth is logged as -z, so that it points down as in
# the figures (Fig. 4, 9), and the plot's title says so.
NEGATED = frozenset({"z", "z_cmd", "z_hat"})
LIMIT_SERIES = ("/series/propellers/n_min", "/series/propellers/n_max")
SATURATION_SERIES = tuple(f"/series/propellers/saturated_n{i}" for i in range(1, 5))
SERIES_GROUPS = ("speed", "depth", "heading", "propellers", "lq", "attitude")

# --- looks (RGBA) -----------------------------------------------------------------------------
# A measured signal and its command: the command in a muted colour, so the two read as a pair.
SIGNAL_RGBA = (31, 119, 180, 255)
COMMAND_RGBA = (150, 150, 150, 255)
PITCH_RGBA = (214, 39, 40, 255)  # roll and pitch share a plot
THROUGH_WATER_RGBA = (44, 160, 44, 255)  # u_r beside u (over the ground) and the command
CURRENT_RGBA = (0, 170, 255, 255)
ESTIMATE_RGBA = (255, 127, 14, 255)  # the filter's estimates, beside the truth
# One colour per thruster, the same in the time series and the 3-D arrows.
THRUSTER_RGBA = (
    (31, 119, 180, 255),
    (44, 160, 44, 255),
    (148, 103, 189, 255),
    (23, 190, 207, 255),
)
SATURATED_RGBA = (230, 30, 30, 255)
DEAD_RGBA = (128, 128, 128, 255)  # a lost or stuck thruster
LIMIT_RGBA = (200, 60, 60, 255)
HULL_RGBA = (242, 191, 26, 255)  # the MJCF hull's rgba (0.95 0.75 0.1)
SHROUD_RGBA = (50, 50, 50, 255)
TRAIL_RGBA = (255, 140, 0, 255)
BASIN_RGBA = (140, 150, 165, 255)
WATER_RGBA = (50, 115, 190, 70)  # translucent: the hull stays visible through it
# Events by kind: a contact or a saturation is a warning, a constraint violation an error,
# anything else (a contact ending, a waypoint reached, ...) information.
EVENT_RGBA = {"contact": (230, 30, 30, 255), "saturation": (255, 200, 0, 255)}
VIOLATION_RGBA = (220, 0, 220, 255)
OTHER_EVENT_RGBA = (120, 200, 255, 255)
EVENT_LEVEL = {"contact": "WARN", "saturation": "WARN"}

# Sizes in the scene's units (m), chosen relative to the hull so they scale with the model.
TRAIL_RADIUS_FRACTION = 0.1  # of the hull radius
ARROW_RADIUS_FRACTION = 0.08
MARKER_RADIUS_FRACTION = 0.5
AXES_HULL_LENGTHS = 0.7
OPEN_WATER_MARGIN_HULL_LENGTHS = 3.0
# A thruster's arrow is one hull diameter long at the bollard pull (n = n_max, u = 0), so the
# arrows are readable next to the hull whatever the coefficient file says.
ARROW_DIAMETERS_AT_BOLLARD = 1.0
# The current's arrow: one hull length per m/s (a 0.3 m/s current is 0.75 m long for DUSAUV),
# its tail one hull diameter above the body origin (NED up), where the hull cannot hide it.
CURRENT_HULL_LENGTHS_PER_MPS = 1.0
CURRENT_ABOVE_HULL_DIAMETERS = 1.0
# The eye looks at the middle of the path from the south-west and above (NED direction),
# from as far as the path is long (at least a few hull lengths), so the whole run is in view.
_EYE_DIRECTION_NED = (-1.0, -0.8, -0.9)
_EYE_MIN_HULL_LENGTHS = 4.0


def recording_ids(result: RunResult) -> tuple[str, str]:
    """(application id, recording id), both from the scenario.

    The application id is `auvsim_<scenario name>`. The recording id is the scenario name
    plus a digest of the scenario content, the parameters and the trajectory, so the same
    scenario gives the same id (reproducible files), and two different runs never share one:
    the viewer merges files with equal recording ids, and shows different ones side by side."""
    h = hashlib.sha256()
    h.update(json.dumps(result.scenario.raw, sort_keys=True, default=str).encode())
    h.update(result.vehicle.params.model_dump_json(by_alias=True).encode())
    h.update(",".join(result.columns).encode())
    h.update(np.ascontiguousarray(result.table, dtype="<f8").tobytes())
    name = result.scenario.name
    return f"{APP_PREFIX}_{name}", f"{name}-{h.hexdigest()[:16]}"


def default_eye(result: RunResult, hull: Shape) -> tuple[np.ndarray, np.ndarray]:
    """(eye position, look target) in NED framing the whole path."""
    pos = np.stack([result.column(c) for c in ("x", "y", "z")], axis=1)
    lo, hi = pos.min(axis=0), pos.max(axis=0)
    target = (lo + hi) / 2.0
    hull_length = 2.0 * (hull.half_length + hull.radius)
    distance = max(float(np.linalg.norm(hi - lo)), _EYE_MIN_HULL_LENGTHS * hull_length)
    direction = np.array(_EYE_DIRECTION_NED) / np.linalg.norm(_EYE_DIRECTION_NED)
    return target + distance * direction, target


# Plots whose lines take the thrusters' colours (as the 3-D arrows do) need no legend.
_NO_LEGEND = frozenset({"propellers", "lq"})
# The follow view's eye, from the hull at the start: behind, to port and above (body FRD
# directions, in hull lengths).
_FOLLOW_EYE_HULL_LENGTHS = (-2.0, -1.5, -1.0)


def follow_eye_of(result: RunResult, hull: Shape) -> tuple[np.ndarray, np.ndarray]:
    """(eye, look target) in NED of the view that follows the hull, at the start."""
    start = np.array([result.column(c)[0] for c in ("x", "y", "z")])
    psi = float(result.column("psi")[0])
    hull_length = 2.0 * (hull.half_length + hull.radius)
    back, side, up = (hull_length * k for k in _FOLLOW_EYE_HULL_LENGTHS)
    c, s = math.cos(psi), math.sin(psi)
    offset = np.array([back * c - side * s, back * s + side * c, up])
    return start + offset, start


def default_blueprint(
    result: RunResult,
    *,
    geometry: VehicleGeometry | None = None,
    event_kinds: Iterable[str] = (),
) -> rrb.Blueprint:
    """The 3-D view beside the time series; the trail and the event markers keep their history
    (a per-entity visible time range from the start to the cursor); time panel on sim_time."""
    # rerun takes a while to import; only the functions that record or read need it.
    import rerun as rr
    import rerun.blueprint as rrb

    history = rrb.VisibleTimeRanges(
        [
            rrb.VisibleTimeRange(
                TIMELINE,
                start=rrb.TimeRangeBoundary.infinite(),
                end=rrb.TimeRangeBoundary.cursor_relative(),
            )
        ]
    )
    overrides: dict[str, Any] = {TRAIL: history}
    for kind in sorted(set(event_kinds)):
        overrides[f"{WORLD_EVENTS}/{kind}"] = history
    position, target = default_eye(result, (geometry or result.geometry).hull)
    tank = result.tank
    grid: Any = None
    if is_basin(tank):
        # A 1 m grid on the basin floor gives depth a scale (plane: n . p + d = 0).
        grid = rrb.LineGrid3D(
            visible=True, spacing=1.0, plane=rr.components.Plane3D((0.0, 0.0, 1.0), -tank.floor_z_m)
        )
    view3d = rrb.Spatial3DView(
        origin=WORLD,
        name="vehicle in the basin (NED)",
        overrides=overrides,
        line_grid=grid,
        eye_controls=rrb.EyeControls3D(
            position=tuple(position),
            look_target=tuple(target),
            eye_up=(0.0, 0.0, -1.0),
        ),
    )
    # Beside the overview, a view whose eye follows the hull: from behind, to port and above
    # the start, a few hull lengths away, tracking /world/vehicle as it moves.
    follow_eye, follow_target = follow_eye_of(result, (geometry or result.geometry).hull)
    follow = rrb.Spatial3DView(
        origin=WORLD,
        name=FOLLOW_VIEW_NAME,
        overrides=overrides,
        line_grid=grid,
        eye_controls=rrb.EyeControls3D(
            position=tuple(follow_eye),
            look_target=tuple(follow_target),
            eye_up=(0.0, 0.0, -1.0),
            tracking_entity=VEHICLE,
        ),
    )
    names = {
        "speed": "speed u (m/s)",
        "depth": "depth, down (−z, m)",
        "heading": "heading ψ (deg from north)",
        "propellers": "propellers n (rev/s), red: saturated",
        "lq": "LQ outputs u_T",
        "attitude": "roll φ, pitch θ (deg)",
    }
    plots = [
        rrb.TimeSeriesView(
            origin=f"{SERIES}/{g}",
            name=names[g],
            # Small legends in a corner; none where the colours are the thrusters'.
            plot_legend=rrb.PlotLegend(
                corner=rrb.components.Corner2D.RightBottom, visible=g not in _NO_LEGEND
            ),
        )
        for g in SERIES_GROUPS
        if g != "lq" or "uT1" in result.columns
    ]
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Horizontal(view3d, follow, column_shares=[3, 2]),
                rrb.TextLogView(origin=EVENTS, name="events"),
                row_shares=[4, 1],
            ),
            rrb.Grid(*plots, grid_columns=2),
            column_shares=[3, 2],
        ),
        rrb.TimePanel(timeline=TIMELINE, expanded=True),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        collapse_panels=False,
    )
