"""`FossenPhysics`: a `fossen`-family vehicle in MuJoCo with Fossen's matrix model injected
exactly (sim/dynamics/fossen.py), as `AUVPhysics` (sim/world/python_physics.py) injects the
paper's law.

At every RK4 stage the control callback computes nu_dot = M^-1 F of Fossen's model (M = M_RB +
M_A, so the added mass acts in full, which MuJoCo's scalar body mass cannot hold), maps it
onto the free joint's qacc and applies qfrc_applied = M_mj qacc - (qfrc_passive - qfrc_bias),
so that MuJoCo's own integration produces exactly that acceleration.

The thrusters: each actuator's control is the thrust it is told to give (N, within its curve's
limits), held over the step. With a time constant tau > 0 the thrust acting follows it with a
first-order lag, solved exactly: at a stage of the step at time t, f(t) = f_cmd + (f_0 -
f_cmd) exp(-(t - t_0) / tau), from the thrust f_0 at the step's start t_0. The integrator then
sees the lag's smooth response within the step (MuJoCo's own activation filter, integrated
with the state, loses RK4's order: 2.6 cm over 30 s where this is 1e-5 m). `set_command` takes
normalised commands through each thruster's curve (sim/dynamics/thruster_curve.py);
`set_thrust` takes the thrusts an allocation asks for.
"""

from __future__ import annotations

from collections.abc import Callable

import mujoco
import numpy as np

from sim.dynamics import libm
from sim.dynamics.fossen import ALL_TERMS, FossenTerms, accelerations, water_of
from sim.dynamics.fossen_data import FossenVehicle
from sim.errors import InputError, one_line
from sim.world import frames
from sim.world.injection import check_step, injecting, register
from sim.world.vehicle_model import load_spec, vehicle_body


def thrust_actuators(spec: mujoco.MjSpec, vehicle: FossenVehicle) -> None:
    """Each thruster's actuator (the one on its site) controls its thrust (N), limited to its
    curve's range; a fin's or a propeller's carries its command (rad, rev/s) unlimited, since
    the servo limits its position where it acts, not the command; none has an activation (the
    lags are `FossenPhysics`' own)."""
    on_site = {a.target: a for a in spec.actuators}
    for site in vehicle.actuator_sites:
        if on_site.get(site) is None:
            raise InputError(vehicle.mjcf_path, f"site.{site}", "no actuator on this site")
    for t in vehicle.thrusters:
        act = on_site[t.site]
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.ctrlrange = [t.curve.min_thrust_N, t.curve.max_thrust_N]
        act.dyntype = mujoco.mjtDyn.mjDYN_NONE
    for a in (*vehicle.fins, *vehicle.propellers):
        act = on_site[a.site]
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
        act.dyntype = mujoco.mjtDyn.mjDYN_NONE


def thruster_actuators(model: mujoco.MjModel, vehicle: FossenVehicle) -> np.ndarray:
    """(K,) the id of each actuator, in the vehicle's order (thrusters, fins, propellers):
    the one on its site."""
    site_of = {int(model.actuator_trnid[i, 0]): i for i in range(model.nu)}
    return np.array([site_of[model.site(s).id] for s in vehicle.actuator_sites], dtype=int)


def servo_positions_mixed(
    start: np.ndarray,
    command: np.ndarray,
    limits: np.ndarray,
    tau_s: np.ndarray,
    elapsed_s: float | np.ndarray,
    servo: np.ndarray,
) -> np.ndarray:
    """The actuators' states `elapsed_s` into a step (..., K): a servo's (fins, propellers:
    `servo` (K,)) the clamped exact response (sim/dynamics/fossen_actuators.py::
    servo_positions), a thruster's the exact lag of its (saturated) command; limits (..., K,
    2). One vehicle's (K,) at a number `elapsed_s`, or a batch's (N, K) at (N, 1). Each
    decay is evaluated once, as the plugin does (fossen.c, auvsim_fossen_servo_positions_mixed)."""
    lagged = tau_s > 0.0
    decay = libm.exp(-elapsed_s / np.where(lagged, tau_s, 1.0))
    thrust = np.where(lagged, command + (start - command) * decay, command)
    if not servo.any():
        return thrust
    lo, hi = limits[..., 0], limits[..., 1]
    p0 = np.clip(start, lo, hi)
    servos = np.clip(np.where(lagged, command + (p0 - command) * decay, command), lo, hi)
    return np.where(servo, servos, thrust)


class FossenPhysics:
    """The MuJoCo model and data of one `fossen`-family vehicle, in the paper's frames.

    `terms` switches terms of Fossen's model off (sim/dynamics/fossen.py::FossenTerms);
    `current_ned` is a constant, irrotational current (3,), NED m/s (None: still water)."""

    def __init__(
        self,
        model: mujoco.MjModel,
        vehicle: FossenVehicle,
        *,
        terms: FossenTerms = ALL_TERMS,
        current_ned: np.ndarray | None = None,
    ) -> None:
        self.model = model
        self.data = mujoco.MjData(model)
        self.vehicle = vehicle
        self.law = vehicle.model
        self.terms = terms
        self.current_ned = None if current_ned is None else np.asarray(current_ned, dtype=float)
        self.body_id = vehicle_body(model)
        joint = int(model.body_jntadr[self.body_id])
        self.qpos_adr = int(model.jnt_qposadr[joint])
        self.dof_adr = int(model.jnt_dofadr[joint])
        self.actuator_ids = thruster_actuators(model, vehicle)
        self._tau = vehicle.actuator_time_constants
        # Fins and propellers: servos whose positions clamp at their limits (their commands
        # do not); thrusters: their command saturates, the thrust lags it.
        self._servo = np.zeros(self._tau.size, dtype=bool)
        self._servo[len(vehicle.thrusters) :] = True
        self._limits = vehicle.actuator_limits
        # The state acting at the start of the step (the lag's) and that start's time.
        self._f0 = np.zeros(self._tau.size)
        self._t0 = 0.0
        # The current's rate (NED, m/s^2) from the time `_current_t0` (s): b + rate (t - t0).
        self.current_rate_ned: np.ndarray | None = None
        self.current_t0 = 0.0
        self.external_wrench: np.ndarray | None = None
        self.inject = True
        self._res = np.zeros(model.nv)
        self._qacc = np.zeros(model.nv)
        self._warnings = np.zeros(len(self.data.warning), dtype=int)
        register(model, self)
        self.forward()

    @classmethod
    def from_vehicle(
        cls,
        vehicle: FossenVehicle,
        *,
        terms: FossenTerms = ALL_TERMS,
        current_ned: np.ndarray | None = None,
        edit: Callable[[mujoco.MjSpec], None] | None = None,
    ) -> FossenPhysics:
        """The vehicle's MJCF with its thrust actuators set up (`thrust_actuators`), changed by
        `edit` (a basin, a timestep), compiled."""
        spec = load_spec(vehicle.mjcf_path)
        thrust_actuators(spec, vehicle)
        if edit is not None:
            edit(spec)
        try:
            model = spec.compile()
        except Exception as exc:
            raise InputError(vehicle.mjcf_path, None, f"cannot compile: {one_line(exc)}") from None
        return cls(model, vehicle, terms=terms, current_ned=current_ned)

    # --- state, in the paper's frames ------------------------------------------------------
    @property
    def time(self) -> float:
        return float(self.data.time)

    def _R_mj(self) -> np.ndarray:
        quat = self.data.qpos[self.qpos_adr + 3 : self.qpos_adr + 7]
        return frames.rotation_mj_from_quat(quat / np.linalg.norm(quat))

    def eta(self) -> np.ndarray:
        """[x, y, z, phi, theta, psi]: NED position (m) and zyx Euler angles (rad)."""
        return frames.eta_from_qpos(self.data.qpos[self.qpos_adr : self.qpos_adr + 7])

    def nu(self) -> np.ndarray:
        """[u, v, w, p, q, r]: body velocity (FRD, m/s and rad/s)."""
        return frames.nu_from_qvel(self.data.qvel[self.dof_adr : self.dof_adr + 6], self._R_mj())

    def state(self) -> np.ndarray:
        """The 12 states [eta, nu]."""
        return np.concatenate([self.eta(), self.nu()])

    def set_state(
        self, eta: np.ndarray, nu: np.ndarray, thrust_N: np.ndarray | None = None
    ) -> None:
        """Place the vehicle at eta (NED, rad) with body velocity nu; `thrust_N` (K,) sets the
        thrusts acting now (the lag's states) and commanded."""
        qpos = frames.qpos_from_eta(np.asarray(eta, dtype=float))
        self.data.qpos[self.qpos_adr : self.qpos_adr + 7] = qpos
        R_mj = frames.rotation_mj_from_quat(qpos[3:])
        self.data.qvel[self.dof_adr : self.dof_adr + 6] = frames.qvel_from_nu(
            np.asarray(nu, dtype=float), R_mj
        )
        if thrust_N is not None:
            self.set_thrust_state(thrust_N)
        self._t0 = float(self.data.time)
        self.forward()

    def set_time(self, t_s: float) -> None:
        """Set the physics clock to t (s) between steps. The lag's state is dated by the
        clock (the thrust acting at the step's start), so it moves with it: what `thrust()`
        and a forward pass report is the thrust acting now, not the lag's response over the
        jump."""
        self.data.time = t_s
        self._t0 = float(t_s)

    def set_thrust_state(self, thrust_N: np.ndarray) -> None:
        """Command the thrusts (N, (K,), saturated) and make them the lag's state, the thrust
        acting now, without moving the vehicle (`set_state` goes through Euler angles)."""
        self.set_thrust(thrust_N)
        self._f0 = self.data.ctrl[self.actuator_ids].copy()
        self._t0 = float(self.data.time)

    def thrust(self) -> np.ndarray:
        """(K,) the thrust each thruster gives now (N): its lag's state, or its command."""
        return self._thrust(self.data)

    def set_thrust(self, thrust_N: np.ndarray) -> None:
        """Tell each actuator what to do ((K,), each in its unit): a thruster the thrust to give
        (N; beyond its curve's range it saturates, the actuators' control range), a fin its
        angle (rad), a propeller its speed (rev/s), whose servos clamp where they act."""
        f = np.asarray(thrust_N, dtype=float)
        if f.shape != self.actuator_ids.shape:
            raise ValueError(f"`thrust_N` must have shape {self.actuator_ids.shape}; got {f.shape}")
        lo, hi = self.model.actuator_ctrlrange[self.actuator_ids].T
        limited = self.model.actuator_ctrllimited[self.actuator_ids].astype(bool)
        self.data.ctrl[self.actuator_ids] = np.where(limited, np.clip(f, lo, hi), f)

    def set_command(self, command: np.ndarray) -> None:
        """Normalised commands (K,) through each thruster's curve (dead band, forward and
        reverse branches) into the thrusts they ask for."""
        command = np.asarray(command, dtype=float)
        if command.shape != self.actuator_ids.shape:
            raise ValueError(f"`command` must have shape {self.actuator_ids.shape}")
        self.set_thrust(
            np.array(
                [t.curve.thrust(c) for t, c in zip(self.vehicle.thrusters, command, strict=True)]
            )
        )

    # --- stepping --------------------------------------------------------------------------
    def forward(self) -> None:
        """mj_forward with the force law injected: accelerations and sensors are current."""
        with injecting():
            mujoco.mj_forward(self.model, self.data)

    def step(
        self,
        nstep: int = 1,
        *,
        qpos: np.ndarray | None = None,
        qvel: np.ndarray | None = None,
    ) -> None:
        """Advance `nstep` physics steps; a diverging state or a MuJoCo warning raises
        `SimulationError` naming the time of the step that failed. With `qpos` (nstep, 7) and
        `qvel` (nstep, 6), the free joint's state after every step is written into them."""
        m, d, dt = self.model, self.data, float(self.model.opt.timestep)
        q, v = slice(self.qpos_adr, self.qpos_adr + 7), slice(self.dof_adr, self.dof_adr + 6)
        with injecting():
            for k in range(nstep):
                t_before = self._t0 = float(d.time)
                mujoco.mj_step(m, d)
                # The lag's state at the step's end: the next step starts from it.
                self._f0, self._t0 = self._thrust_at(float(d.time)), float(d.time)
                self._check(d, t_before + dt)
                if qpos is not None and qvel is not None:
                    qpos[k] = d.qpos[q]
                    qvel[k] = d.qvel[v]

    def _check(self, d: mujoco.MjData, t_s: float) -> None:
        check_step(d, self.dof_adr, self._warnings, t_s)

    # --- the force injection (runs at every RK4 stage) -------------------------------------
    def _thrust(self, d: mujoco.MjData) -> np.ndarray:
        return self._thrust_at(float(d.time))

    def _thrust_at(self, t: float) -> np.ndarray:
        """The thrust acting at time t within the step from `_t0`: the lag's exact response to
        the command held over it (the command itself where tau = 0)."""
        f_cmd = self.data.ctrl[self.actuator_ids]
        return servo_positions_mixed(
            self._f0, f_cmd, self._limits, self._tau, t - self._t0, self._servo
        )

    def _inject(self, m: mujoco.MjModel, d: mujoco.MjData) -> None:
        a = self.dof_adr
        R_mj = d.xmat[self.body_id].reshape(3, 3)  # body FLU -> world NWU
        qvel = d.qvel[a : a + 6]
        nu = frames.nu_from_qvel(qvel, R_mj)
        R_ned = frames.rotation_ned_from_mj(R_mj)
        water = None
        if self.current_ned is not None:
            c, rate = self.current_ned, self.current_rate_ned
            if rate is not None:
                c = c + rate * (float(d.time) - self.current_t0)
            water = water_of(self.law, R_ned, nu, c, rate)
        nu_dot = accelerations(
            self.law,
            R_ned,
            nu,
            self._thrust(d),
            water=water,
            terms=self.terms,
            wrench=self.external_wrench,
        )
        # qacc of the free joint: world-frame d/dt(R v) = R (v_dot + om x v), in MuJoCo's
        # frames (FLU body, NWU world: the paper's y and z flipped), and the body-frame om_dot.
        flip = frames.FLIP
        v_b, om_b = flip * nu[:3], flip * nu[3:]
        qacc = self._qacc
        qacc[a : a + 3] = R_mj @ (flip * nu_dot[:3] + np.cross(om_b, v_b))
        qacc[a + 3 : a + 6] = flip * nu_dot[3:]
        mujoco.mj_mulM(m, d, self._res, qacc)
        np.subtract(self._res, d.qfrc_passive, out=d.qfrc_applied)
        d.qfrc_applied += d.qfrc_bias
