"""`FossenBatchPlant`: N `fossen`-family vehicles on one model compiled with the native plugin
`auvsim.fossen` (sim/world/fossen_plugin.py), stepped by `mujoco.batch.Batch`: the plugin
path's counterpart of `FossenPlant` (sim/world/fossen_plant.py), with its interface, as
`PluginPlant` (sim/world/plant.py) is `PythonPlant`'s.

The model is compiled once (`batch_model`); each simulation's vehicle is its own model
fields, so the vehicles of a batch may differ in every coefficient (a sweep over the sources
of the damping: load_fossen_vehicle(path, spread=...)) but not in structure (the MJCF, the
actuators' sites, the numbers of thrusters, fins, propellers and cross-flow stations, and the
law's switches):

- the law: the numeric `auvsim_fossen.block` (sim/world/fossen_native.py::pack of the
  vehicle's FossenModel with the model's own switches), a row of `numeric_data` each;
- the lags and servos: the numeric `auvsim_fossen.time_constants_s`, in the same row;
- the thrust ranges: `actuator_ctrlrange` (the thrusters'; a fin's or a propeller's command is
  not limited, its servo limits its position: the limits are the block's);
- the body's mass and inertia: `body_mass`, `body_ipos`, `body_iquat`, `body_inertia` from the
  mass, centre of gravity and inertia M_RB is made of (MuJoCo's own dynamics are replaced by
  the plugin's, so these change only rounding and what MuJoCo reports of the body);
- gravity: `opt.gravity`, the vehicle's g (its weight over its mass), which the accelerometer
  reads.

The inputs are those of `FossenPlant`: the actuators' commands, each in its unit (a
thruster's thrust in N, saturated at its range; a fin's angle in rad and a propeller's speed
in rev/s, not clipped: `set_commands`, `set_thrusts`, `thrusts`), a body-frame wrench and a
uniform current b + rate (t - t0) in the plugin's userdata block (the per-sample block of
sim/dynamics/current.py, its rate honoured), and a factor per actuator. DECISION (as in
FossenPlant): the factor multiplies the command an actuator is told, before the lag or the
servo, so a degraded thruster gives that fraction of its (saturated) command with its usual
lag; the plugin needs no change for it. A lost thruster is not a factor 0 but a command of 0,
which the loop gives (sim/dynamics/faults.py).
"""

from __future__ import annotations

from collections.abc import Callable

import mujoco
import mujoco.batch
import numpy as np

from sim.dynamics.fossen import ALL_TERMS, FossenModel, FossenTerms
from sim.dynamics.fossen_data import FossenVehicle
from sim.world import fossen_plugin as fp
from sim.world import frames
from sim.world.fossen_native import (
    TERM_ORDER,
    NativeFossen,
    actuator_geometry,
    actuator_limits,
    block_counts,
    offset,
    pack,
)
from sim.world.fossen_physics import servo_positions_mixed
from sim.world.fossen_plant import checked_current, checked_factors
from sim.world.plant import Steps, advance_batch, batch_threads, per_simulation_inertia
from sim.world.vehicle_model import vehicle_body

# The free joint's sizes: a batch plant's records are the vehicle's joint, all of qpos, qvel.
_NQ, _NV = 7, 6
_IDENTITY_QUAT = np.array([1.0, 0.0, 0.0, 0.0])


def batch_model(
    vehicle: FossenVehicle,
    *,
    terms: FossenTerms = ALL_TERMS,
    edit: Callable[[mujoco.MjSpec], None] | None = None,
) -> mujoco.MjModel:
    """The model of a batch of `vehicle`'s kind: build_fossen_model with `edit` (a basin, a
    timestep), its vehicle body compiled as not `simple` so that every simulation may have
    its own centre of gravity and principal axes (plant.py::per_simulation_inertia)."""

    def edited(spec: mujoco.MjSpec) -> None:
        if edit is not None:
            edit(spec)
        per_simulation_inertia(spec)

    return fp.build_fossen_model(vehicle, terms=terms, edit=edited)


def model_terms(model: mujoco.MjModel) -> FossenTerms:
    """The law's switches in the compiled model's block (the terms it was built with)."""
    start = offset("terms")
    values = model.numeric(fp.BLOCK).data[start : start + len(TERM_ORDER)]
    return FossenTerms(**{n: bool(v) for n, v in zip(TERM_ORDER, values, strict=True)})


def body_fields(law: FossenModel) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
    """(mass, ipos (3,), iquat (4,), principal inertia (3,)) of the vehicle body in MuJoCo's
    frames from the mass, centre of gravity and inertia about it that M_RB is made of: what
    MuJoCo's compiler makes of the MJCF's <inertial> (fossen_data.py holds the MJCF to these
    values). A tensor diagonal in MuJoCo's axes keeps its order and the identity quaternion,
    as `diaginertia` compiles; another is turned to its principal axes."""
    I_mj = np.outer(frames.FLIP, frames.FLIP) * np.asarray(law.inertia_kg_m2, dtype=float)
    ipos = frames.FLIP * np.asarray(law.r_G_m, dtype=float)
    if not np.any(I_mj - np.diag(np.diag(I_mj))):
        return float(law.mass_kg), ipos, _IDENTITY_QUAT.copy(), np.diag(I_mj).copy()
    values, vectors = np.linalg.eigh(I_mj)
    if np.linalg.det(vectors) < 0.0:
        vectors[:, 0] = -vectors[:, 0]  # a proper rotation
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(vectors).reshape(9))
    return float(law.mass_kg), ipos, quat, values


def _simple_allows(ipos: np.ndarray, iquat: np.ndarray) -> bool:
    """Whether a `simple` body (MuJoCo: inertial frame = body frame) can take these."""
    return not np.any(ipos) and np.array_equal(iquat, _IDENTITY_QUAT)


class FossenBatchPlant:
    """N `fossen`-family vehicles on one model with the `auvsim.fossen` plugin (`batch_model`,
    or sim/world/fossen_plugin.py::build_fossen_model), stepped by `mujoco.batch.Batch`:
    each sample is one `rollout` call. `vehicles[i]` is simulation i's vehicle: its
    coefficients, lags and servos, thrust ranges, inertia and g are its own model fields (the
    module docstring); they share the model's MJCF, actuator geometry, counts and switches.
    The K actuators are the vehicle's in its order (thrusters, fins, propellers): `nthruster`
    counts them all. `nthread` 0: `plant.py::batch_threads`."""

    def __init__(
        self, model: mujoco.MjModel, vehicles: list[FossenVehicle], *, nthread: int = 0
    ) -> None:
        if not vehicles:
            raise ValueError("a plant needs at least one vehicle")
        lay = fp.layout(model)
        if model.nq != _NQ or model.nv != _NV:
            raise ValueError(
                f"a batch plant's model must have the vehicle's free joint only "
                f"(nq {model.nq}, nv {model.nv})"
            )
        K = lay.K
        self.model = model
        self.vehicles = list(vehicles)
        self.nsim = N = len(vehicles)
        self.nthruster = K
        self.dt = float(model.opt.timestep)
        self._act_ids = lay.actuators
        terms = model_terms(model)
        block = model.numeric(fp.BLOCK)
        tau = model.numeric(fp.TIME_CONSTANTS)
        block_adr, tau_adr = int(block.adr[0]), int(tau.adr[0])
        # The structure every vehicle shares: the counts and the actuators' geometry (the
        # sites fix it).
        structure = (block_counts(block.data), actuator_geometry(block.data))
        K_T = structure[0][0]
        # Fins and propellers: servos whose positions clamp (their commands do not).
        self._servo = np.arange(K) >= K_T
        body = vehicle_body(model)
        simple = bool(model.body_simple[body])

        self.batch = b = mujoco.batch.Batch(model, N, nthread=nthread or batch_threads(N))
        self._qpos, self._qvel = b.bind("qpos"), b.bind("qvel")
        self._ctrl, self._userdata = b.bind("ctrl"), b.bind("userdata")
        self._plugin_state = b.bind("plugin_state")
        # A derived field is copied out of the calls made after it is bound: bind it first.
        self._sensordata = b.bind("sensordata")
        self._time = b.bind("time")
        self._f0 = slice(lay.state.start, lay.state.stop - 1)  # the lag's thrusts (K)
        self._t0 = lay.state.stop - 1  # and their time
        self._wrench, self._current = lay.userdata["wrench"], lay.userdata["current"]

        numeric = b.expand("numeric_data")
        fields = {
            name: b.expand(name)
            for name in ("body_mass", "body_ipos", "body_iquat", "body_inertia")
        }
        ctrlrange, gravity = b.expand("actuator_ctrlrange"), b.expand("opt.gravity")
        # (N, K, 2) each command's range: a thruster's thrust range (N); a fin's or a
        # propeller's (-inf, inf), its command not limited (as FossenPlant.thrust_limits).
        self.thrust_limits = np.empty((N, K, 2))
        # (N, K, 2) the range each actuator's state is clamped to where it acts: a fin's angle
        # limit, a propeller's speeds (the block's; a thruster's row is its thrust range).
        self._limits = np.empty((N, K, 2))
        self._tau = np.empty((N, K))
        # A vehicle given more than once (a batch of one vehicle's starts) is made once.
        made: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray, tuple]] = {}
        for i, v in enumerate(vehicles):
            if id(v) not in made:
                made[id(v)] = self._vehicle_fields(v, i, K, terms, structure, simple)
            law, lags, limits, (mass, ipos, iquat, inertia) = made[id(v)]
            numeric[i, block_adr : block_adr + law.size] = law
            numeric[i, tau_adr : tau_adr + K] = lags
            fields["body_mass"][i, body] = mass
            fields["body_ipos"][i, body] = ipos
            fields["body_iquat"][i, body] = iquat
            fields["body_inertia"][i, body] = inertia
            thrusters = self._act_ids[~self._servo]
            ctrlrange[i, thrusters] = limits[~self._servo]
            gravity[i] = (0.0, 0.0, -v.model.weight_N / v.model.mass_kg)
            self._limits[i] = limits
            self.thrust_limits[i] = np.where(self._servo[:, None], [-np.inf, np.inf], limits)
            self._tau[i] = lags
        b.set_const()
        # Where a command saturates: a thruster's range; a servo's command is not clipped.
        self._lo = self.thrust_limits[..., 0].copy()
        self._hi = self.thrust_limits[..., 1].copy()
        # The commands as told (saturated) and each actuator's factor on them.
        self._command = np.zeros((N, K))
        self._factor = np.ones((N, K))
        self._warnings = b.warning[..., 1].copy()
        self._steps: dict[int, np.ndarray] = {}
        self._told()
        b.forward()

    @staticmethod
    def _vehicle_fields(
        v: FossenVehicle,
        i: int,
        K: int,
        terms: FossenTerms,
        structure: tuple[tuple[int, ...], tuple[np.ndarray, np.ndarray]],
        simple: bool,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, tuple]:
        """Vehicle i's law block, lags and servos (K,), ranges (K, 2) and body fields, checked
        against the model's structure: ValueError for what the plugin would refuse mid-step."""
        if v.model.actuators != K:
            raise ValueError(f"vehicle {i} has {v.model.actuators} actuators; the model has {K}")
        law = pack(v.model, terms)
        counts, (positions, axes) = structure
        if block_counts(law) != counts:
            raise ValueError(
                f"vehicle {i} has {block_counts(law)} thrusters, fins, propellers and "
                f"cross-flow stations; the model's have {counts}"
            )
        mine = actuator_geometry(law)
        if not (np.array_equal(mine[0], positions) and np.array_equal(mine[1], axes)):
            raise ValueError(
                f"vehicle {i}'s actuator positions or axes are not the model's (its sites)"
            )
        NativeFossen(v.model, terms)  # the C law takes it (M symmetric positive definite)
        lags = np.asarray(v.actuator_time_constants, dtype=float)
        # A thruster's control range; a fin's or a propeller's limits where its servo acts.
        limits = actuator_limits(law)
        for k, t in enumerate(v.thrusters):
            limits[k] = (t.curve.min_thrust_N, t.curve.max_thrust_N)
        inertia = body_fields(v.model)
        if simple and not _simple_allows(inertia[1], inertia[2]):
            raise ValueError(
                f"vehicle {i}'s centre of gravity or principal axes move the body's inertial "
                "frame: compile the model with fossen_batch.batch_model (not `simple`)"
            )
        return law, lags, limits, inertia

    # --- commands and inputs ---------------------------------------------------------------
    def _told(self, ids: np.ndarray | None = None) -> None:
        """Each actuator of the vehicles `ids` (None: all) told its command times its factor,
        a thruster's clipped to its range as FossenPhysics.set_thrust does (a no-op: the
        factor is in [0, 1] and the range holds 0, but the same arithmetic as FossenPlant's);
        a servo's not clipped (its range is infinite here)."""
        rows = slice(None) if ids is None else ids
        f = self._factor[rows] * self._command[rows]
        told = np.minimum(np.maximum(f, self._lo[rows]), self._hi[rows])
        if ids is None:
            self._ctrl[:, self._act_ids] = told
        else:
            self._ctrl[np.ix_(ids, self._act_ids)] = told

    def set_commands(self, f_cmd: np.ndarray) -> None:
        """Command the actuators (N, K), each in its unit, held over the next steps: a
        thruster's thrust (N) saturates at its range, a fin's angle (rad) and a propeller's
        speed (rev/s) are not clipped; then each factor scales its command. What acts follows
        with the thruster's lag, or the servo's clamped response."""
        f = self._per_thruster(f_cmd, "f_cmd")
        self._command[:] = np.minimum(np.maximum(f, self._lo), self._hi)
        self._told()

    def set_thrusts(self, thrust_N: np.ndarray, which: np.ndarray) -> None:
        """Set the actuators (N, K) of the vehicles `which` (N,, bool), each in its unit:
        their commands and their lags' and servos' states (what acts now: what each actuator
        is told, its factor applied, so that it holds; a servo beyond its limits acts at its
        limit), then a forward pass (FossenPlant.set_thrusts)."""
        f = self._per_thruster(thrust_N, "thrust_N")
        ids = np.flatnonzero(self._mask(which))
        self._command[ids] = np.minimum(np.maximum(f, self._lo), self._hi)[ids]
        self._told(ids)
        self._plugin_state[ids, self._f0] = self._ctrl[np.ix_(ids, self._act_ids)]
        self._plugin_state[ids, self._t0] = self._time[ids]
        self.batch.forward()

    def set_propellers(self, thrust_N: np.ndarray, which: np.ndarray) -> None:
        """`set_thrusts`, under the name the loop gives setting what the actuators do now
        (sim/world/plant.py's `Plant` protocol)."""
        self.set_thrusts(thrust_N, which)

    def thrusts(self) -> np.ndarray:
        """(N, K) what each actuator acts with now, each in its unit, at the clock's time
        (fossen_plugin.thrust, over the batch): a thruster's thrust (N), after saturation, its
        factor and the lag's exact response to the held command from its state; a fin's angle
        (rad) or a propeller's speed (rev/s), its servo's clamped exact response."""
        f0 = self._plugin_state[:, self._f0]
        t0 = self._plugin_state[:, self._t0]
        cmd = np.minimum(np.maximum(self._ctrl[:, self._act_ids], self._lo), self._hi)
        elapsed = (self._time - t0)[:, None]
        return servo_positions_mixed(f0, cmd, self._limits, self._tau, elapsed, self._servo)

    def propeller_speeds(self) -> np.ndarray:
        """`thrusts()`: what the loop logs of the actuators (each in its unit: N for a
        thruster, rad for a fin, rev/s for a propeller)."""
        return self.thrusts()

    def set_inputs(
        self,
        *,
        wrench: np.ndarray | None = None,
        thrust_factor: np.ndarray | None = None,
        current: np.ndarray | None = None,
    ) -> None:
        """Per-vehicle inputs held over the next steps; None leaves an input as it is. All are
        checked before any is applied (ValueError).

        `wrench` (N, 6): a body-frame wrench about the body origin, FRD (N, N m), that sees
        the added mass. `thrust_factor` (N, K), each finite and in [0, 1]: the fraction of its
        command each actuator is told (the module docstring). `current` (N, 7): the current's
        per-sample block (b (NED, m/s), its rate (m/s^2), the sample's start time t0 (s)): the
        vehicle's uniform current c(t) = b + rate (t - t0) at every depth, in the model's
        current frame (FossenPhysics' current_ned, current_rate_ned, current_t0)."""
        N = self.nsim
        factor = None if thrust_factor is None else checked_factors(thrust_factor, N, self.K)
        if wrench is not None:
            wrench = np.asarray(wrench, dtype=float)
            if wrench.shape != (N, 6):
                raise ValueError(f"`wrench` must have shape {(N, 6)}; got {wrench.shape}")
        if current is not None:
            current = checked_current(current, N)
        if wrench is not None:
            self._userdata[:, self._wrench] = wrench
        if current is not None:
            self._userdata[:, self._current] = current
        if factor is not None:
            self._factor[:] = factor
            self._told()

    # --- stepping ---------------------------------------------------------------------------
    def advance(self, nstep: int, active: np.ndarray) -> Steps:
        """Advance every `active` (N,) vehicle by `nstep` physics steps (one rollout call);
        a vehicle held still takes the clock of those stepped, its lag's state with it (the
        thrust acting stays), as FossenPlant's do."""
        active = self._mask(active)
        steps, self._warnings = advance_batch(
            self.batch,
            nstep,
            active,
            qpos=self._qpos,
            qvel=self._qvel,
            time=self._time,
            dt=self.dt,
            step_times=self._step_times(nstep),
            warnings=self._warnings,
        )
        held = np.flatnonzero(~active)
        if held.size:
            self._plugin_state[held, self._t0] = self._time[held]
        return steps

    def _step_times(self, nstep: int) -> np.ndarray:
        """dt, 2 dt, ... nstep dt: the steps' times after the sample's start (made once)."""
        times = self._steps.get(nstep)
        if times is None:
            times = self._steps[nstep] = self.dt * np.arange(1, nstep + 1)
        return times

    # --- state ------------------------------------------------------------------------------
    def set_joint_state(self, qpos: np.ndarray, qvel: np.ndarray) -> None:
        """Place every vehicle: free-joint qpos (N, 7) and qvel (N, 6); forward after."""
        self._qpos[:] = qpos
        self._qvel[:] = qvel
        self.batch.forward()

    def place(self, which: np.ndarray, qpos: np.ndarray, qvel: np.ndarray) -> None:
        """Put the vehicles `which` (indices) at free-joint states qpos (n, 7), qvel (n, 6);
        the others stay where they are; sensors follow."""
        self._qpos[which] = qpos
        self._qvel[which] = qvel
        self.batch.forward()

    def rewind(self) -> None:
        """Every vehicle's clock back to 0 s, its lag's state with it (the thrust acting
        stays: fossen_plugin.set_time)."""
        self._time[:] = 0.0
        self._plugin_state[:, self._t0] = 0.0

    def sensordata(self) -> np.ndarray:
        """(N, nsensordata): MuJoCo's sensor readings at the current state."""
        self.batch.forward()  # sensors describe the state a step ago until a forward pass
        return self._sensordata.copy()

    def joint_state(self) -> tuple[np.ndarray, np.ndarray]:
        """(qpos (N, 7), qvel (N, 6)) of each vehicle's free joint now."""
        return self._qpos.copy(), self._qvel.copy()

    # --- checks -----------------------------------------------------------------------------
    @property
    def K(self) -> int:
        return self.nthruster

    def _per_thruster(self, values: np.ndarray, name: str) -> np.ndarray:
        values = np.asarray(values, dtype=float)
        if values.shape != (self.nsim, self.K):
            raise ValueError(f"`{name}` must have shape {(self.nsim, self.K)}; got {values.shape}")
        return values

    def _mask(self, which: np.ndarray) -> np.ndarray:
        which = np.asarray(which)
        if which.shape != (self.nsim,) or which.dtype != bool:
            raise ValueError(f"a vehicle mask must be ({self.nsim},) bool; got {which.shape}")
        return which
