"""N vehicles' episodes on one loop: what the environment and the vector environment share.

`Episodes` drives a `sim.run.loop.Loop` of N scenarios that keeps no rows (`log=False`), the
runner's loop with the same plant, parts and instruments: every step holds the N propeller
commands over one control sample (`Loop.act`), brings the clearance tracker up to date
where it matters (`ClearancePart.flush_if_near`), reads the next sample (`Loop.observe`,
exactly once a sample: the instruments draw their noise there) and the true state
(`Loop.state`, `Loop.run_time`), and says what the step was worth and whether the episode is
over. `restart(which, seeds)` starts vehicles again from their scenario's beginning
(`Loop.restart`: a fresh run of the scenario with that `[run] seed`, its water too: a varying
current's process starts again from its own `[current.variation] seed`, which a run's
`[run] seed` does not change). When every vehicle starts again the loop's clock does too
(and the plant's), so that the episodes are those fresh runs to the bit; a vehicle started
alone (the vector env's autoreset) runs on the loop's later clock: the same to rounding where
a current varies in time, bit for bit elsewhere.

The observation of a vehicle is one row of `obs`, named by `Episodes.observation_names`: what
its instruments report (controllers/protocol.py's `MEASURED`) and its commands: `COMMANDED`
(u_cmd, z_cmd, psi_cmd: `OBSERVATION_NAMES`), or for a batch told positions (a vehicle that
holds station, the commands part's `positions`) x_cmd, y_cmd, z_cmd, psi_cmd
(`POSITION_OBSERVATION_NAMES`), as trajectory.csv logs them. The actions are one command per
thruster of the vehicle's model, each clipped to that thruster's range: propeller speeds
(rev/s) for the paper's family, thrusts (N) for the `fossen` family
(`FossenThruster.thrust_limits_N`).

An episode ends (`terminated`) at a contact or divergence; a `[checks]` margin is a penalty
of the reward at every sample the hull is inside it (`inside_margins`), unless the
environment is told `terminate_on_margin=True`, where a broken margin ends the episode and
its penalty is paid once (the behaviour before issue 28).
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium.error import ResetNeeded

from controllers.protocol import COMMANDED, MEASURED, POSITION_COMMANDED
from sim.dynamics.faults import fault_events
from sim.envs.reward import reward_weights, tank_reward
from sim.errors import InputError, one_line
from sim.events import Contact, Event, sorted_events
from sim.run.families.fossen import FossenSetup
from sim.run.loop import Loop
from sim.run.result import STATE_COLUMNS
from sim.run.scenario import Scenario, load_scenario, with_overrides
from sim.world import frames
from sim.world.clearance import ClearanceTracker, rounded

OBSERVATION_NAMES = (*MEASURED, *COMMANDED)
# A vehicle told positions: the position, the depth and the heading it is told.
POSITION_OBSERVATION_NAMES = (*MEASURED, *POSITION_COMMANDED, *COMMANDED[1:])
# The unit of each observation of OBSERVATION_NAMES (SI units and radians, as trajectory.csv).
OBSERVATION_UNITS: dict[str, str] = {
    "t": "s",
    **dict.fromkeys(("x", "y", "z"), "m"),
    **dict.fromkeys(("phi", "theta", "psi"), "rad"),
    **dict.fromkeys(("u", "v", "w", "u_r", "v_r", "w_r"), "m/s"),
    **dict.fromkeys(("p", "q", "r"), "rad/s"),
    **dict.fromkeys(("ax", "ay", "az"), "m/s^2"),
    "u_cmd": "m/s",
    "z_cmd": "m",
    "psi_cmd": "rad",
}
# ... and of every observation either set of names has.
_UNITS = {**OBSERVATION_UNITS, **dict.fromkeys(POSITION_COMMANDED, "m")}
# info["state"]: the true state, trajectory.csv's state columns.
STATE_NAMES = ("t", *STATE_COLUMNS)
# Why an episode was terminated, in the order they are looked at ("margin" only where the
# environment is told `terminate_on_margin=True`).
CAUSES = ("diverged", "contact", "margin")

_MEAS = len(MEASURED)
# The tracking errors' columns: of the state (u, z, psi) and of the commands.
_ERROR_STATE = np.array([STATE_NAMES.index(n) for n in ("u", "z", "psi")])
_ERROR_COMMAND = slice(len(MEASURED), len(OBSERVATION_NAMES))
# The horizontal position's columns of the state (x, y).
_POSITION_STATE = np.array([STATE_NAMES.index(n) for n in ("x", "y")])
# What the actions are, by force-law family: the command's name, its unit.
_ACTUATORS = {"jun2005": ("propeller commands", "rev/s"), "fossen": ("thrusts", "N")}
# The dtype kinds an action may have: signed and unsigned integers, floats. Not bools,
# complex numbers (whose cast drops the imaginary part), strings or objects.
_REAL_KINDS = "iuf"


def scenario_of(value: Any, overrides: Mapping[str, Any] | None = None) -> Scenario:
    """A scenario from a `Scenario` or a scenario file's path, with `overrides` merged into
    its tables (`sim.run.scenario.with_overrides`). A path that is not a file, or anything
    else, is an `InputError` naming the keyword `scenario`."""
    if isinstance(value, Scenario):
        sc = value
    elif isinstance(value, str | os.PathLike):
        path = Path(value)
        if not path.is_file():
            raise InputError(path, "scenario", "scenario file not found")
        sc = load_scenario(path.resolve())
    elif value is None:
        raise InputError(None, "scenario", "missing: a scenario file's path or a Scenario")
    else:
        raise InputError(
            None,
            "scenario",
            f"must be a scenario file's path or a Scenario, got {type(value).__name__}",
        )
    if overrides is not None:
        if not isinstance(overrides, Mapping):
            raise InputError(
                None, "overrides", f"must be a mapping of tables, got {type(overrides).__name__}"
            )
        sc = with_overrides(sc, overrides)
    if sc.controller is None:
        raise InputError(
            sc.path,
            "open_loop",
            "the environment observes and rewards the [[commands]] of a [controller] "
            "scenario; this one is an [open_loop] schedule",
        )
    return sc


def check_keywords(unknown: Mapping[str, Any], known: Sequence[str]) -> None:
    """A keyword the environment does not take is an `InputError` naming it."""
    for key in unknown:
        raise InputError(None, key, f"unknown keyword (known: {', '.join(known)})")


def observation_units(names: Sequence[str]) -> dict[str, str]:
    """The unit of each observation of `names`."""
    return {name: _UNITS[name] for name in names}


def thruster_ranges(setup: Any, K: int) -> tuple[np.ndarray, np.ndarray]:
    """(K,) (K,): the lowest and highest command of each thruster of a run's setup: its
    thrust limits (N) for a `fossen` vehicle, the propellers' [n_min, n_max] (rev/s) shared
    by all four of the paper's vehicle."""
    if isinstance(setup, FossenSetup):
        # each actuator's range in its unit: a thrust (N), a fin's angle (rad), a
        # propeller's speed (rev/s)
        limits = setup.vehicle.actuator_limits
        return limits[:, 0].copy(), limits[:, 1].copy()
    thrust = setup.vehicle.params.thrust
    return np.full(K, float(thrust.n_min)), np.full(K, float(thrust.n_max))


def actions_of(action: Any, shape: tuple[int, ...], what: str, unit: str = "rev/s") -> np.ndarray:
    """`action` as a float64 array of `shape`: real numbers only (an array of bools, complex
    numbers, strings or objects is a `TypeError`), of that shape (else a `ValueError`).
    `what` says what it must be, e.g. "an action is K propeller commands"; `unit` is theirs."""
    a = np.asarray(action)
    if a.dtype.kind not in _REAL_KINDS:
        raise TypeError(f"{what} (real numbers, {unit}), got an array of dtype {a.dtype}")
    if a.shape != shape:
        raise ValueError(f"{what}, got shape {a.shape}")
    return a.astype(np.float64, copy=False)


def check_flag(value: Any, key: str) -> bool:
    """A keyword that is true or false (a bool, not a number)."""
    if not isinstance(value, bool):
        raise InputError(None, key, f"must be true or false, got {value!r}")
    return value


def inside_margins(tracker: ClearanceTracker, run_time: np.ndarray, qpos: np.ndarray) -> np.ndarray:
    """(N,) bool: whether each vehicle's hull, at the free-joint poses qpos (N, 7) (MuJoCo's)
    and the times run_time (N,) in its run, is nearer than its `[checks]` margin to a face
    whose margin window has begun: the tracker's own comparison, of this pose alone
    (sim/world/clearance.py, `ClearanceTracker.below_margin_at`)."""
    return tracker.below_margin_at(run_time, qpos)


def check_seed(seed: Any, key: str = "seed") -> int:
    """A run seed: an int in [0, 2**63)."""
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer):
        raise InputError(None, key, f"must be an int, got {type(seed).__name__}")
    if not 0 <= int(seed) < 2**63:
        raise InputError(None, key, f"must be in [0, 2**63), got {seed}")
    return int(seed)


@dataclass
class Outcome:
    """What one step came to, per vehicle (N,): its reward, whether the episode ended (a
    contact, divergence, a broken margin where that ends it: `cause`, '' otherwise) or
    reached the scenario's duration, and the events of the step (None when no vehicle had
    any)."""

    reward: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    cause: list[str] | None
    events: list[list[Event]] | None


class Episodes:
    """The episodes of N vehicles on one `Loop` of `scenarios` (which share what a batch
    shares: the time grid, the basin, the physics path, the kind of controller). `reward`:
    weights replacing the scenarios' `[reward]`; `normalized`: actions in [-1, 1] for each
    thruster's range (`lo`, `hi`: [n_min, n_max] rev/s, or a `fossen` thruster's thrust limits
    in N); `keep_rows`: keep vehicle 0's rows (the episode's table); `terminate_on_margin`:
    a broken `[checks]` margin ends the episode (else it is a penalty at every sample inside
    it)."""

    def __init__(
        self,
        scenarios: Sequence[Scenario],
        *,
        reward: Mapping[str, Any] | None = None,
        normalized: bool = False,
        keep_rows: bool = False,
        terminate_on_margin: bool = False,
    ) -> None:
        check_flag(normalized, "normalized_actions")
        self.terminate_on_margin = check_flag(terminate_on_margin, "terminate_on_margin")
        self.weights = reward_weights(scenarios, reward)
        try:
            self.loop = loop = Loop(list(scenarios), log=False)
        except InputError:
            raise
        except ValueError as exc:  # what a batch's vehicles must share
            raise InputError(None, "scenario", one_line(exc)) from None
        self.n = N = loop.n
        self.normalized = normalized
        self.samples = loop.grid.samples
        self.control_dt_s = loop.grid.control_dt_s
        # K, one action per thruster of the vehicle's model (sim/run/loop.py: Loop.thrusters).
        self.thrusters = K = len(loop.thrusters)
        self.family = loop.family.name
        # Each action's column name (n1, T1, delta_rudder, ...) and what the actions are.
        self.actuator_columns = loop.actuator_columns
        self.action_what, self.action_unit = _ACTUATORS[self.family]
        setup0 = loop.setups[0]
        if isinstance(setup0, FossenSetup) and not setup0.vehicle.told_thrust:
            self.action_what = "actuator commands"
            self.action_unit = ", ".join(setup0.vehicle.actuator_units)
        ranges = [thruster_ranges(s, K) for s in loop.setups]
        self._lo = np.array([lo for lo, _ in ranges]).reshape(N, K)
        self._hi = np.array([hi for _, hi in ranges]).reshape(N, K)
        # Each vehicle's widest range (all its thrusters' for the paper's vehicle).
        self.n_min = self._lo.min(axis=1)
        self.n_max = self._hi.max(axis=1)
        # The effort's scale: one per vehicle for the paper's family (its thrusters share a
        # range: the reward's bits as they were), one per thruster otherwise.
        self.n_scale = (
            np.maximum(np.abs(self.n_min), np.abs(self.n_max))
            if self.family == "jun2005"
            else np.maximum(np.abs(self._lo), np.abs(self._hi))
        )
        # The ranges as the float32 action space holds them: an action at a float32 bound
        # means the thruster's limit itself.
        self._lo32 = self._lo.astype(np.float32).astype(np.float64)
        self._hi32 = self._hi.astype(np.float32).astype(np.float64)
        self._mid = 0.5 * (self._lo + self._hi)
        self._half = 0.5 * (self._hi - self._lo)
        commands = loop.part("commands")
        # A batch told positions observes them (the commands part logs them so too).
        self.positions = bool(getattr(commands, "positions", False))
        self.observation_names = POSITION_OBSERVATION_NAMES if self.positions else OBSERVATION_NAMES
        self.obs = np.zeros((N, len(self.observation_names)))
        self.state = np.zeros((N, len(STATE_NAMES)))
        self.n_held = np.zeros((N, K))
        self.steps = np.zeros(N, dtype=np.int64)
        self.seeds = np.array([sc.run.seed for sc in loop.scenarios], dtype=np.int64)
        # Where the reward's speed is through the water: a vehicle in a current whose
        # controller holds the speed through the water (the paper's u).
        water = loop.part("water")
        self._through_water = (
            None
            if water is None
            else np.array(
                [
                    water.has(i)
                    and sc.controller is not None
                    and sc.controller.speed_reference == "water"
                    for i, sc in enumerate(loop.scenarios)
                ]
            )
        )
        # The events: how many of each source's a vehicle's episode has handed out.
        self._seen_contacts = np.zeros(N, dtype=np.int64)
        self._seen_waypoints = np.zeros(N, dtype=np.int64)
        self._seen_control = np.zeros(N, dtype=np.int64)
        self._guided = (
            []
            if commands is None
            else [i for i, g in enumerate(commands.guidance) if g is not None]
        )
        self._faults: list[list[tuple[int, Event]]] | None = None
        faults = loop.part("faults")
        if faults is not None:
            dt = self.control_dt_s
            self._faults = [
                [(round(e.t_s / dt), e) for e in fault_events(faults.schedule, i)]  # type: ignore[attr-defined]
                for i in range(N)
            ]
        self._control_events = loop.control.designs is not None
        # The clearance tracker's flags, as of the steps it had been fed (`count`) then.
        self._tracked = -1
        self._flags = (np.zeros(N, dtype=bool), np.zeros(N, dtype=bool))
        self.keep_rows = keep_rows
        self._none = np.zeros(N, dtype=bool)
        self.started = False  # a `restart` has read the first sample
        self.rows: list[np.ndarray] = []
        self.events: list[Event] = []  # vehicle 0's episode's, with keep_rows

    # --- the actions ---------------------------------------------------------------------
    def propeller_commands(self, action: np.ndarray) -> np.ndarray:
        """(N, K) the actuator commands (propeller speeds in rev/s, or thrusts in N) of actions
        (N, K): clipped to each thruster's range, or mapped from [-1, 1] onto it
        (`normalized`). A non-finite action is a `ValueError` naming the first one (vehicle
        and thruster: n1, or T1 for thrusts) and its value."""
        finite = np.isfinite(action)
        if not finite.all():
            bad = np.argwhere(~finite)
            i, j = (int(x) for x in bad[0])
            who = f"vehicle {i}'s " if self.n > 1 else ""
            more = f" ({len(bad) - 1} more not finite)" if len(bad) > 1 else ""
            name = self.actuator_columns[j]
            raise ValueError(
                f"actions must be finite numbers: {who}{name} is {float(action[i, j])}{more}"
            )
        n = self.n_held
        if self.normalized:
            np.minimum(np.maximum(action, -1.0, out=n), 1.0, out=n)
            n *= self._half
            n += self._mid
        else:
            np.minimum(np.maximum(action, self._lo, out=n), self._hi, out=n)
            # Only the float32 bound itself: a float64 command just inside the range (a
            # controller's) is held as given, bit for bit.
            np.copyto(n, self._lo, where=action == self._lo32)
            np.copyto(n, self._hi, where=action == self._hi32)
        return n

    # --- the loop ------------------------------------------------------------------------
    def restart(self, which: np.ndarray, seeds: np.ndarray) -> None:
        """Start the vehicles `which` (indices) again from their beginning, their instruments
        seeded by `seeds` (one run seed each), and read the sample at hand: every vehicle's
        (the loop reads them all at once), so `which` should be all of them."""
        self._restart(which, seeds)
        self.observe()
        self.started = True

    def _restart(self, which: np.ndarray, seeds: np.ndarray) -> None:
        which = np.asarray(which, dtype=np.int64)
        seeds = np.asarray(seeds, dtype=np.int64)
        loop = self.loop
        if np.unique(which).size == self.n:
            # Every vehicle starts again: so does the loop's clock, and the plant's with it,
            # so that what reads the time (a varying current's interpolation within a
            # sample, b0 + rate (t - t0)) rounds as in a fresh run: the episode is that run
            # to the bit, whatever the episodes before it.
            loop.rewind()
        loop.restart(which, seeds)
        self.steps[which] = 0
        self.seeds[which] = seeds
        self._seen_contacts[which] = 0
        self._seen_waypoints[which] = 0
        self._seen_control[which] = 0
        self._tracked = -1
        if self.keep_rows and 0 in which:
            self.rows, self.events = [], []

    def observe(self) -> None:
        """The sample at hand into `obs` (the readings and the commands) and `state` (the
        vehicles' time in their runs and their true state)."""
        loop = self.loop
        meas, cmd = loop.observe()
        obs = self.obs
        obs[:, :_MEAS] = meas.values.T
        if self.positions:
            obs[:, _MEAS : _MEAS + 2] = cmd.position.T
            obs[:, _MEAS + 2 :] = cmd.values[1:].T
        else:
            obs[:, _MEAS:] = cmd.values.T
        state = self.state
        state[:, 0] = loop.run_time
        state[:, 1:] = loop.state()

    def step(
        self,
        action: np.ndarray,
        restart: np.ndarray | None = None,
        seeds: np.ndarray | None = None,
    ) -> Outcome:
        """Hold the actions (N, K) over one control sample, then read the next. The vehicles
        `restart` (N,) bool, if any, do not move: they start again from their beginning with
        the run seeds `seeds` (one each) at the next sample instead, and what the outcome says
        of them is meaningless. Before the first `restart` there is no sample to act on:
        gymnasium's `ResetNeeded`."""
        if not self.started:
            raise ResetNeeded("step() before reset(): call reset() first")
        loop = self.loop
        n = self.propeller_commands(action)
        again = None if restart is None or not restart.any() else np.flatnonzero(restart)
        if again is not None:
            loop.active[again] = False
        if loop.active.any():
            loop.act(n)
            loop.part("clearance").flush_if_near()
        self.steps += 1
        if self.keep_rows:
            self.rows.append(np.concatenate([self.state[0], loop.last_logged()[0]]))
        sample = None if self._faults is None else self.steps - 1
        if again is not None:
            assert seeds is not None
            self._restart(again, seeds)
        self.observe()
        return self._outcome(sample)

    def _outcome(self, sample: np.ndarray | None) -> Outcome:
        loop = self.loop
        tracker = loop.part("clearance").tracker
        fed = tracker.count != self._tracked  # steps the tracker has not seen since: new flags
        if fed:
            self._flags = (tracker.in_contact, tracker.margin_broken)
            self._tracked = tracker.count
        events, touched = self._step_events(sample, contacts=fed)
        in_contact, broken = self._flags
        contact = in_contact if touched is None else in_contact | touched
        diverged = ~loop.active
        if self.terminate_on_margin:
            terminated = diverged | contact | broken
            margin = broken
        else:
            terminated = diverged | contact
            margin = self._inside_margins()
        cause = None
        if terminated.any():
            cause = [
                "diverged" if d else "contact" if c else "margin" if b else ""
                for d, c, b in zip(diverged, contact, broken, strict=True)
            ]
        # The tracking errors: the true speed, depth and heading against the commands (the
        # loop's buffer: a batch told positions does not observe u_cmd).
        cmd = self.loop.cmd
        commanded = self.obs[:, _ERROR_COMMAND] if not self.positions else cmd.values.T
        errors = self.state[:, _ERROR_STATE] - commanded
        if self._through_water is not None and self._through_water.any():
            errors[:, 0] -= np.where(self._through_water, self._current_surge(), 0.0)
        told_speed = np.isfinite(cmd.u_cmd)
        if not told_speed.all():
            errors[:, 0] = np.where(told_speed, errors[:, 0], 0.0)
        position = None
        if self.positions:
            d = self.state[:, _POSITION_STATE] - cmd.position.T
            told_position = np.isfinite(d).all(axis=1)
            position = np.where(told_position, (d * d).sum(axis=1), 0.0)
        reward = tank_reward(
            self.weights,
            errors=errors,
            n=self.n_held,
            n_scale=self.n_scale,
            contact=contact,
            margin=margin,
            position=position,
        )
        if self.keep_rows and events is not None:
            self.events += events[0]
        return Outcome(reward, terminated, self.steps >= self.samples, cause, events)

    def _inside_margins(self) -> np.ndarray:
        """(N,) bool: each hull inside a `[checks]` margin now (none where no vehicle's
        margin weighs: the reward would not change)."""
        if not self.weights.margin.any():
            return self._none
        qpos, _ = self.loop.plant.joint_state()
        tracker = self.loop.part("clearance").tracker
        return inside_margins(tracker, self.state[:, 0], qpos) & self.loop.active

    def _current_surge(self) -> np.ndarray:
        """(N,) the current's component along each body's x axis at its origin now (m/s)."""
        water = self.loop.part("water")
        assert water is not None
        qpos, _ = self.loop.plant.joint_state()
        R_ned = frames.rotation_ned_from_mj(frames.rotation_mj_from_quat(qpos[:, 3:7]))
        return water.velocity_in_body(self.loop.k, -qpos[:, 2], R_ned)[:, 0]

    def _step_events(
        self, sample: np.ndarray | None, *, contacts: bool = True
    ) -> tuple[list[list[Event]] | None, np.ndarray | None]:
        """The events of the step per vehicle, their times in its run (None: no vehicle had
        any), and whether each vehicle's hull touched a wall or the floor in the step (None:
        none did). `contacts`: the clearance tracker has been fed steps since the last look
        (else it has no new contacts)."""
        loop, N = self.loop, self.n
        touched: np.ndarray | None = None
        out: list[list[Event]] | None = None

        def bucket(i: int) -> list[Event]:
            nonlocal out
            if out is None:
                out = [[] for _ in range(N)]
            return out[i]

        tracker = loop.part("clearance").tracker
        counts = (
            np.fromiter(map(len, tracker.events), dtype=np.int64, count=N)
            if contacts
            else self._seen_contacts
        )
        start = loop.clock.start
        for i in np.flatnonzero(counts > self._seen_contacts):
            for ev in tracker.events[i][self._seen_contacts[i] :]:
                if isinstance(ev, Contact):
                    if touched is None:
                        touched = np.zeros(N, dtype=bool)
                    touched[i] = True
                # The tracker's times are the loop's clock: the vehicle's run began at start.
                bucket(i).append(
                    ev if start[i] == 0.0 else replace(ev, t_s=rounded(ev.t_s - start[i]))
                )
            self._seen_contacts[i] = counts[i]
        if self._guided:
            guidance = loop.part("commands").guidance  # type: ignore[union-attr]
            for i in self._guided:
                g = guidance[i]
                if g is not None and len(g.events) > self._seen_waypoints[i]:
                    bucket(i).extend(g.events[self._seen_waypoints[i] :])
                    self._seen_waypoints[i] = len(g.events)
        if self._faults is not None and sample is not None:
            for i, listed in enumerate(self._faults):
                for k, ev in listed:
                    if k == sample[i]:
                        bucket(i).append(ev)
        if self._control_events:
            for i in range(N):
                done = loop.control.events(i)
                if len(done) > self._seen_control[i]:
                    bucket(i).extend(done[self._seen_control[i] :])
                    self._seen_control[i] = len(done)
        if out is not None:
            out = [sorted_events(e) if len(e) > 1 else e for e in out]
        return out, touched
