"""`RunResult`: what a finished (or diverged) run hands to its readers.

One row per control sample in the paper's frames and SI units (`columns` names them), plus
typed fields for everything else a run produces: its events, the clearance report, the
paper's statements checked, the waypoint guidance's progress, the surface effects it used and
the vehicle geometry the recording draws. The writers (sim.outputs) read only this.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from controllers.design_cache import Provenance
from sim.dynamics.fossen_data import FossenVehicle
from sim.dynamics.state import (
    ANGULAR_VELOCITY,
    ATTITUDE,
    LINEAR_VELOCITY,
    POSITION,
    STATE_NAMES,
)
from sim.dynamics.vehicle import Vehicle
from sim.events import Event
from sim.run.records import (
    FaultsRecord,
    GuidanceRecord,
    NavigationRecord,
    Record,
    SensingRecord,
    SurfaceRecord,
)
from sim.run.scenario import Scenario
from sim.world.clearance import ClearanceReport
from sim.world.tank import Tank
from sim.world.vehicle_model import VehicleGeometry

# trajectory.csv's state columns: the state's names (sim/dynamics/state.py), in its order.
STATE_COLUMNS = STATE_NAMES
# One column per thruster of the vehicle's model, numbered 1..K in the model's actuator order
# (sim/world/vehicle_model.py::thruster_names), of each of these families, with its unit: the
# propeller speeds acting (n1..nK) of the paper's family, the thrusts acting (T1..TK) of a
# vehicle whose thrusters are told a thrust (the fossen family), the LQ's outputs u_Ti = eta_i
# - 1 (eq. 10), and with surface effects on each thruster's emergence factor on eq. (10)'s
# loads (kT1..kTK).
THRUSTER_COLUMN_UNITS: dict[str, str] = {"n": "rev/s", "T": "N", "uT": "1", "kT": "1"}
_THRUSTER_COLUMN = re.compile(r"(n|T|uT|kT)([1-9][0-9]*)")


def thruster_columns(family: str, thrusters: int) -> tuple[str, ...]:
    """`family`1 .. `family`K: one column per thruster (`THRUSTER_COLUMN_UNITS`' families)."""
    if family not in THRUSTER_COLUMN_UNITS:
        raise ValueError(f"no thruster column family {family!r}")
    return tuple(f"{family}{k}" for k in range(1, thrusters + 1))


def base_columns(thrusters: int, actuators: str = "n") -> tuple[str, ...]:
    """What every run logs first: t, the states and what the K actuators do: the propeller
    speeds n1..nK (`actuators` "n"), or the thrusts T1..TK ("T")."""
    return ("t", *STATE_COLUMNS, *thruster_columns(actuators, thrusters))


def surface_columns(thrusters: int) -> tuple[str, ...]:
    """With surface effects on: kT1..kTK and the hull's buoyancy fraction B_eff/B."""
    return (*thruster_columns("kT", thrusters), "B_frac")


# With a current: the velocity relative to the water, nu_r's linear part (body FRD).
CURRENT_COLUMNS = ("u_r", "v_r", "w_r")
# The unit of each trajectory column but the thrusters' ("1": dimensionless). The data files keep SI
# units and radians; what is printed or written to summary.json names its unit (README, "Units").
COLUMN_UNITS: dict[str, str] = {
    "t": "s",
    **dict.fromkeys((*POSITION, "x_cmd", "y_cmd", "z_cmd"), "m"),
    **dict.fromkeys((*ATTITUDE, "psi_cmd"), "rad"),
    **dict.fromkeys((*LINEAR_VELOCITY, "u_cmd", *CURRENT_COLUMNS), "m/s"),
    **dict.fromkeys(ANGULAR_VELOCITY, "rad/s"),
    # The PID autopilot's (controllers/pid.py): its pitch command, its loops' outputs, the
    # integral of its speed error (those of depth, m s, and heading, rad s, have no suffix).
    "theta_cmd": "rad",
    # The depth-and-heading autopilot's (controllers/depth_heading.py): its reference heading
    # and rate, its filtered depth setpoint.
    "psi_d": "rad",
    "r_d": "rad/s",
    "z_d": "m",
    **dict.fromkeys(("n_speed", "n_pitch", "n_yaw"), "rev/s"),
    "int_e_u": "m",
    "B_frac": "1",
    # The navigation's estimate (sim/run/parts/navigation.py): where it thought it was.
    **dict.fromkeys(("x_hat", "y_hat", "x_hat_sd", "y_hat_sd"), "m"),
    **dict.fromkeys(("xy_hat_corr", "dvl_scale_hat", "fixes_used", "fixes_rejected"), "1"),
    "heading_error_hat": "rad",
    # A dynamic-positioning controller's (controllers/station_keeping.py): the generalized
    # force it asked the thrust allocation for, body FRD about the body origin.
    **dict.fromkeys(("tau_X", "tau_Y", "tau_Z"), "N"),
    **dict.fromkeys(("tau_K", "tau_M", "tau_N"), "N m"),
    # Adaptive line-of-sight guidance's (sim/run/alos.py): the cross-track and vertical-track
    # errors and the crab-angle estimates.
    **dict.fromkeys(("y_e", "z_e"), "m"),
    **dict.fromkeys(("beta_hat", "alpha_hat"), "rad"),
}
# How a unit is written at the end of a key in summary.json (`t_s`, `u_mps`, `phi_rad`);
# a dimensionless value keeps its bare name.
UNIT_SUFFIXES: dict[str, str] = {
    "s": "_s",
    "m": "_m",
    "rad": "_rad",
    "deg": "_deg",
    "m/s": "_mps",
    "rad/s": "_radps",
    "rev/s": "_rps",
    "N": "_N",
    "N m": "_Nm",
    "1": "",
}


def column_unit(column: str, thrusters: int) -> str:
    """The unit of a trajectory column of a run whose vehicle has `thrusters` thrusters: a
    thruster's column (n1..nK, uT1..uTK, kT1..kTK) has its family's, any other its own in
    `COLUMN_UNITS`, and a column of no known unit (a user controller's, or an n5 of a vehicle
    with four thrusters) is "1"."""
    found = _THRUSTER_COLUMN.fullmatch(column)
    if found is not None and int(found.group(2)) <= thrusters:
        return THRUSTER_COLUMN_UNITS[found.group(1)]
    return COLUMN_UNITS.get(column, "1")


def key_with_unit(column: str, thrusters: int) -> str:
    """A trajectory column's key in summary.json: its name with its unit's suffix."""
    return column + UNIT_SUFFIXES[column_unit(column, thrusters)]


@dataclass
class RunResult:
    """A finished (or diverged) run: one row per control sample, and what happened."""

    scenario: Scenario
    # The paper's vehicle (sim/dynamics/vehicle.py), or a fossen-family one (FossenVehicle).
    vehicle: Vehicle | FossenVehicle
    tank: Tank
    geometry: VehicleGeometry
    columns: tuple[str, ...]
    table: np.ndarray
    steps: int
    wall_time_s: float
    clearance: ClearanceReport
    # Which force-law path ran: "plugin" (sim/world/native running the law of
    # sim/dynamics/native) or "python".
    physics: str = "plugin"
    # "ok", "diverged" (the physics), or "failed" (the controller raised or returned what is
    # not propeller speeds): the run stopped early and the table is its partial log.
    status: str = "ok"
    message: str = ""
    # Contacts, waypoints reached, faults, ... (sim/events.py), sorted by time.
    events: list[Event] = field(default_factory=list)
    # The scenario's [[paper_checks]] evaluated (sim.run.paper_checks); None without any.
    paper_checks: list[dict[str, Any]] | None = None
    # Waypoint guidance's progress (sim.run.guidance.LOSGuidance.report); None without it.
    guidance: GuidanceRecord | None = None
    # The surface effects switched on, their parameters and provenance; None when all off.
    surface_effects: SurfaceRecord | None = None
    # The instruments' grade and values and the estimator (sim/run/parts/sensing.py); None
    # with the ideal instruments and no filter.
    sensors: SensingRecord | None = None
    # The scenario's thruster faults and the controller's designs for them; None without.
    faults: FaultsRecord | None = None
    # The navigation and its largest error (sim/run/parts/navigation.py); None without
    # [navigation].
    navigation: NavigationRecord | None = None
    # Where each design of the controller came from (computed or cached, and a digest of its
    # arrays: controllers/design_cache.py); empty for a controller without designs.
    designs: list[Provenance] = field(default_factory=list)
    # The features' own records by their summary.json key (`[[disturbances]]`' ...), in the
    # registry's order of finishing: the readers take them from here without naming them.
    records: dict[str, Record] = field(default_factory=dict)
    # What MuJoCo warned of while it stepped this vehicle (its own messages).
    mujoco_warnings: list[str] = field(default_factory=list)

    @property
    def thrusters(self) -> int:
        """K, the vehicle's thrusters (its model's, as the geometry has them): the columns
        n1..nK."""
        return int(self.geometry.thruster_positions.shape[0])

    @property
    def told_thrust(self) -> bool:
        """Whether the vehicle's actuators are all thrusters told a thrust (N: columns T1..TK,
        the BlueROV2 Heavy) rather than propeller speeds (rev/s: n1..nK, the paper's) or
        named actuators of their own units (`named_actuators`)."""
        return isinstance(self.vehicle, FossenVehicle) and self.vehicle.told_thrust

    @property
    def named_actuators(self) -> bool:
        """Whether the vehicle's actuators are fins and propellers, each logged by name in its
        unit (delta_<fin> in rad, n_<propeller> in rev/s: the REMUS 100)."""
        return isinstance(self.vehicle, FossenVehicle) and not self.vehicle.told_thrust

    @property
    def actuator_columns(self) -> tuple[str, ...]:
        """What the actuators did: n1..nK (rev/s), T1..TK (N) for thrusters told a thrust, or
        each actuator by name (`named_actuators`)."""
        if isinstance(self.vehicle, FossenVehicle):
            return self.vehicle.actuator_columns
        return thruster_columns("n", self.thrusters)

    @property
    def actuator_units(self) -> tuple[str, ...]:
        """The unit of each of `actuator_columns`."""
        if isinstance(self.vehicle, FossenVehicle):
            return self.vehicle.actuator_units
        return ("rev/s",) * self.thrusters

    def thruster_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """(lo, hi), each (K,): every actuator's least and greatest value, in the unit of its
        column of `actuator_columns`."""
        if isinstance(self.vehicle, FossenVehicle):
            limits = self.vehicle.actuator_limits
            return limits[:, 0], limits[:, 1]
        t = self.vehicle.params.thrust
        K = self.thrusters
        return np.full(K, t.n_min), np.full(K, t.n_max)

    @property
    def partial(self) -> bool:
        return self.status != "ok"

    def column(self, name: str) -> np.ndarray:
        """One column of the trajectory by name."""
        return self.table[:, self.columns.index(name)]

    def as_dict(self) -> dict[str, np.ndarray]:
        return {c: self.table[:, i] for i, c in enumerate(self.columns)}
