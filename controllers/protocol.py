"""The controller protocol: what a controller of a run sees, and what it returns.

Every control sample (0.1 s) the runner calls

    n_cmd = controller(measurement, command)

for all N vehicles of a batch at once, and holds the propeller-speed commands n_cmd, shape
(N, K) in rev/s, one column per thruster of the vehicle's model in its order (K =
`ControllerSpec.n_thrusters`), over the sample's physics steps (zero-order hold); the
simulator clips them to each vehicle's [n_min, n_max]. The built-in controllers (the
open-loop schedule, the LQ, the LQG, the reconfigurable LQ, the PID autopilot) implement it,
and so can a user's own code (docs/controllers.md).

A controller sees only what the vehicle's instruments report and what it is told to do,
never the simulator: `Measurement` has attributes named like trajectory.csv's columns, each
an array of shape (N,), in SI units and radians, in the paper's frames (NED earth, depth
positive down; FRD body):

    t                  the sample time (s)
    x, y               the position fix (NED, m): an ideal fix, or with [navigation] the
                       vehicle's own estimate (dead reckoning and acoustic fixes)
    z                  the depth sensor (m, positive down)
    phi, theta, psi    the compass / attitude reference (rad)
    u, v, w            the DVL in bottom-track: the velocity over the ground (m/s, body FRD)
    u_r, v_r, w_r      the DVL in water-track: the velocity through the water (m/s); in still
                       water the same readings as u, v, w
    p, q, r            the gyros (rad/s, body FRD)
    ax, ay, az         the accelerometers: specific force (m/s^2, body FRD)

and `fresh[name]`, (N,) bool, True where that reading is a new update at this sample (a
slower sensor between updates, or a DVL that lost bottom lock, repeats its last reading).
`Command` has `u_cmd` (m/s), `z_cmd` (m) and `psi_cmd` (rad), each (N,): the scenario's
command schedule and waypoint guidance (NaN where nothing is commanded, as in an open-loop
scenario); a vehicle that holds a position (a dynamic-positioning controller) is told
`x_cmd`, `y_cmd` (NED, m) as well, NaN for one that is told a speed.

The arrays are the runner's own buffers, overwritten at the next sample: a controller that
keeps a value between samples keeps a copy (`np.copy(measurement.z)`). A user's controller
(`type = "python"`, or one given in Python) sees read-only views of them: writing into one
raises numpy's ValueError, a failure of the controller, so that it cannot change what the run
logs of its instruments and commands.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

from sim.dynamics.state import STATE_NAMES

# The measured signals, in the order of the runner's buffer: the time, the state's readings
# (sim/dynamics/state.py), the DVL's water track and the accelerometers.
MEASURED = ("t", *STATE_NAMES, "u_r", "v_r", "w_r", "ax", "ay", "az")
COMMANDED = ("u_cmd", "z_cmd", "psi_cmd")
# What a vehicle that holds a position is told besides depth and heading (NaN otherwise).
POSITION_COMMANDED = ("x_cmd", "y_cmd")
_INDEX = {name: i for i, name in enumerate(MEASURED)}


@dataclass(frozen=True, eq=False)
class Measurement:
    """What the instruments report at one control sample, for N vehicles: one (N,) array per
    name of `MEASURED` (rows of `values`, shape (len(MEASURED), N)) and whether each reading
    is fresh (`valid`, the same shape, bool)."""

    values: np.ndarray
    valid: np.ndarray

    @classmethod
    def empty(cls, n_vehicles: int) -> Measurement:
        return cls(
            np.zeros((len(MEASURED), n_vehicles)),
            np.ones((len(MEASURED), n_vehicles), dtype=bool),
        )

    @property
    def n_vehicles(self) -> int:
        return int(self.values.shape[1])

    @property
    def t(self) -> np.ndarray:
        """(N,) sample time (s)."""
        return self.values[0]

    @property
    def x(self) -> np.ndarray:
        """(N,) position fix, north (m)."""
        return self.values[1]

    @property
    def y(self) -> np.ndarray:
        """(N,) position fix, east (m)."""
        return self.values[2]

    @property
    def z(self) -> np.ndarray:
        """(N,) depth sensor (m, positive down)."""
        return self.values[3]

    @property
    def phi(self) -> np.ndarray:
        """(N,) roll (rad)."""
        return self.values[4]

    @property
    def theta(self) -> np.ndarray:
        """(N,) pitch (rad)."""
        return self.values[5]

    @property
    def psi(self) -> np.ndarray:
        """(N,) heading (rad)."""
        return self.values[6]

    @property
    def u(self) -> np.ndarray:
        """(N,) DVL bottom-track surge, over the ground (m/s)."""
        return self.values[7]

    @property
    def v(self) -> np.ndarray:
        """(N,) DVL bottom-track sway (m/s)."""
        return self.values[8]

    @property
    def w(self) -> np.ndarray:
        """(N,) DVL bottom-track heave (m/s)."""
        return self.values[9]

    @property
    def p(self) -> np.ndarray:
        """(N,) roll rate (rad/s)."""
        return self.values[10]

    @property
    def q(self) -> np.ndarray:
        """(N,) pitch rate (rad/s)."""
        return self.values[11]

    @property
    def r(self) -> np.ndarray:
        """(N,) yaw rate (rad/s)."""
        return self.values[12]

    @property
    def u_r(self) -> np.ndarray:
        """(N,) DVL water-track surge, through the water (m/s)."""
        return self.values[13]

    @property
    def v_r(self) -> np.ndarray:
        """(N,) DVL water-track sway (m/s)."""
        return self.values[14]

    @property
    def w_r(self) -> np.ndarray:
        """(N,) DVL water-track heave (m/s)."""
        return self.values[15]

    @property
    def ax(self) -> np.ndarray:
        """(N,) specific force along x (m/s^2)."""
        return self.values[16]

    @property
    def ay(self) -> np.ndarray:
        """(N,) specific force along y (m/s^2)."""
        return self.values[17]

    @property
    def az(self) -> np.ndarray:
        """(N,) specific force along z (m/s^2)."""
        return self.values[18]

    @property
    def fresh(self) -> Mapping[str, np.ndarray]:
        """name -> (N,) bool: the reading is a new update at this sample."""
        return _Fresh(self.valid)

    def rows(self, names: tuple[str, ...]) -> np.ndarray:
        """(N, len(names)) the readings of `names`, one column each (a copy)."""
        return self.values[[_INDEX[n] for n in names]].T

    def fresh_rows(self, names: tuple[str, ...]) -> np.ndarray:
        """(N, len(names)) bool: whether each of those readings is fresh (a copy)."""
        return self.valid[[_INDEX[n] for n in names]].T


@dataclass(frozen=True)
class _Fresh(Mapping[str, np.ndarray]):
    valid: np.ndarray

    def __getitem__(self, name: str) -> np.ndarray:
        return self.valid[_INDEX[name]]

    def __iter__(self):
        return iter(MEASURED)

    def __len__(self) -> int:
        return len(MEASURED)


@dataclass(frozen=True, eq=False)
class Command:
    """What the vehicles are told to hold at one sample: `u_cmd` (m/s), `z_cmd` (m, depth)
    and `psi_cmd` (rad), rows of `values` (3, N), and the position `x_cmd`, `y_cmd` (NED, m),
    rows of `position` (2, N), NaN where a vehicle is told a speed instead."""

    values: np.ndarray
    position: np.ndarray = field(default_factory=lambda: np.full((2, 0), np.nan))

    @classmethod
    def empty(cls, n_vehicles: int) -> Command:
        return cls(
            np.full((len(COMMANDED), n_vehicles), np.nan),
            np.full((len(POSITION_COMMANDED), n_vehicles), np.nan),
        )

    @property
    def u_cmd(self) -> np.ndarray:
        return self.values[0]

    @property
    def z_cmd(self) -> np.ndarray:
        return self.values[1]

    @property
    def psi_cmd(self) -> np.ndarray:
        return self.values[2]

    @property
    def x_cmd(self) -> np.ndarray:
        return self.position[0]

    @property
    def y_cmd(self) -> np.ndarray:
        return self.position[1]

    def rows(self) -> np.ndarray:
        """(N, 3) [u_cmd, z_cmd, psi_cmd] per vehicle (a copy)."""
        return self.values.T.copy()

    def setpoints(self) -> np.ndarray:
        """(N, 4) [x_cmd, y_cmd, z_cmd, psi_cmd] per vehicle (a copy): a position-holding
        controller's setpoint."""
        return np.column_stack([self.position.T, self.values[1], self.values[2]])


@dataclass(frozen=True)
class ControllerSpec:
    """What a controller is built for: `n_vehicles` vehicles sampled every `control_dt_s`,
    each with its propeller range [n_min_rps[i], n_max_rps[i]] (rev/s) and its run seed, the
    scenario's `[controller.params]` table, and `thrusters`, the names of the vehicle model's
    thrusters in the order of n_cmd's K columns. For a vehicle whose actuators differ in kind
    (fins in rad and a propeller in rev/s: the REMUS 100), `actuator_limits` (N, K, 2) gives
    each column's range and `actuator_units` its unit (empty: every column is a propeller
    speed, or a thrust, within [n_min_rps, n_max_rps])."""

    n_vehicles: int
    control_dt_s: float
    n_min_rps: np.ndarray
    n_max_rps: np.ndarray
    seeds: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    params: Mapping[str, Any] = field(default_factory=dict)
    thrusters: tuple[str, ...] = ()
    actuator_limits: np.ndarray | None = None
    actuator_units: tuple[str, ...] = ()

    @property
    def n_thrusters(self) -> int:
        """K, the columns of n_cmd."""
        return len(self.thrusters)


class Controller(Protocol):
    """Sets the propeller commands each control sample, for N vehicles at once."""

    def __call__(self, measurement: Measurement, command: Command) -> np.ndarray:
        """(N, K) propeller-speed commands, rev/s (`ControllerSpec.n_thrusters` columns)."""
        ...


@runtime_checkable
class LoggingController(Protocol):
    """A controller that logs values of its own each sample: `columns` names them (new
    trajectory columns, after the commands), `logged()` gives their values (N, len(columns))
    after each call. The runner checks a user's names once, before the run: each a str of
    ASCII letters, digits and '_' not starting with a digit, no two alike, none a column the
    run logs itself (t, the states, n1..nK, the commands, the instruments' and the
    navigation's columns, u_r..w_r, the surface factors); and its values every sample, as it
    does the commands: real numbers (bools too), finite."""

    columns: tuple[str, ...]

    def __call__(self, measurement: Measurement, command: Command) -> np.ndarray: ...

    def logged(self) -> np.ndarray: ...


@runtime_checkable
class RestartingController(Protocol):
    """A controller that keeps state between samples and can start vehicles again:
    `restart(which, seeds)` puts what it keeps of the vehicles `which` (an int array of
    indices) back to its start, as at their first sample (an environment's `reset`). `seeds`
    (int64, one per vehicle of `which`) are their new run seeds, what `ControllerSpec.seeds`
    holds for a fresh run: a controller that draws random numbers seeds them again from these,
    so that an episode after `reset(seed=s)` is the run with `[run] seed = s`. A
    `restart(which)` of one argument is the protocol too, given no seeds (the runner reads the
    signature once, when it builds the controller)."""

    def __call__(self, measurement: Measurement, command: Command) -> np.ndarray: ...

    def restart(self, which: np.ndarray, seeds: np.ndarray) -> None: ...
