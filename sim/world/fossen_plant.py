"""`FossenPlant`: N `fossen`-family vehicles (sim/world/fossen_physics.py) on the Python path,
advanced one control sample at a time with the interface of `PythonPlant` (sim/world/plant.py)
as far as it applies to them.

What differs from DUSAUV's plants, and why:

- The actuators are thrusters told a thrust in N, not propellers told a speed in rev/s:
  `set_commands(f)` takes (N, K) thrusts, `thrusts()` is the counterpart of
  `propeller_speeds()` (the thrust acting now, after saturation and the lag) and
  `set_thrusts(f, which)` that of `set_propellers(n, which)` (commands and lag states).
- The water is the uniform NED current `FossenPhysics` holds: `set_inputs(current=)` takes
  the plant's per-sample block (sim.dynamics.current.sample_inputs), b + rate (t - t0) over the
  sample. A depth profile is not applied (the plant is not given one): the current is the
  same at every depth.
- A vehicle with fins and propellers (the REMUS 100) is told their angles (rad) and speeds
  (rev/s) in its actuators' order; those commands are not limited, their servos clamp the
  positions where they act (sim/dynamics/fossen_actuators.py).
- A thrust factor per thruster (a degraded thruster, sim/dynamics/faults.py). DECISION (the
  same in sim/world/fossen_batch.py::FossenBatchPlant): the factor multiplies the thrust a
  thruster is told, before the lag, so a degraded thruster gives that fraction of its
  (saturated) command with its usual lag, and FossenPhysics and the plugin need no change for
  it. A lost thruster is not a factor 0 but a command of 0, which the loop gives.
- The free surface's effects (DUSAUV's eq. (10) terms near the surface) are not part of the
  `fossen` family: nothing here stands for them.
"""

from __future__ import annotations

import numpy as np

from sim.dynamics.current import INPUT_SIZE
from sim.world.fossen_physics import FossenPhysics
from sim.world.plant import PhysicsPlant

# Where b (NED, m/s) and its rate (m/s^2) sit in the current's per-sample input block
# (sim.dynamics.current.sample_inputs).
_B = slice(0, 3)
_RATE = slice(3, 6)
_T0 = 6


def checked_factors(thrust_factor: np.ndarray, N: int, K: int) -> np.ndarray:
    """(N, K) thrust factors, each finite and in [0, 1] (ValueError otherwise): the fraction
    of its command each thruster is told (FossenPlant and FossenBatchPlant alike)."""
    factor = np.asarray(thrust_factor, dtype=float)
    if factor.shape != (N, K):
        raise ValueError(f"`thrust_factor` must have shape {(N, K)}; got {factor.shape}")
    if not np.all(np.isfinite(factor) & (factor >= 0.0) & (factor <= 1.0)):
        raise ValueError("a thrust factor must be finite and in [0, 1]")
    return factor


def checked_current(current: np.ndarray, N: int) -> np.ndarray:
    """(N, 7) per-sample current blocks, each finite (ValueError for another shape)."""
    current = np.asarray(current, dtype=float)
    if current.shape != (N, INPUT_SIZE):
        raise ValueError(f"`current` must have shape {(N, INPUT_SIZE)}; got {current.shape}")
    if not np.all(np.isfinite(current)):
        raise ValueError("a current block must be finite")
    return current


class FossenPlant(PhysicsPlant):
    """N `FossenPhysics`, each with its own model (MuJoCo's control callback finds a vehicle
    by its model), sharing the thruster count K and the physics time step."""

    def __init__(self, physics: list[FossenPhysics]) -> None:
        if not physics:
            raise ValueError("a plant needs at least one vehicle")
        if len({id(ph.model) for ph in physics}) != len(physics):
            raise ValueError("each vehicle of a FossenPlant needs its own MjModel")
        counts = {ph.actuator_ids.size for ph in physics}
        if len(counts) != 1:
            raise ValueError(f"a batch's vehicles must share the thruster count; got {counts}")
        steps = {float(ph.model.opt.timestep) for ph in physics}
        if len(steps) != 1:
            raise ValueError(f"a batch's vehicles must share the time step; got {steps}")
        super().__init__(physics)
        self.nthruster = counts.pop()
        # (N, K, 2) each thruster's thrust range (N): its actuator's control range; a fin's
        # or a propeller's command is not limited (its servo clamps where it acts).
        self.thrust_limits = np.array(
            [
                np.where(
                    ph.model.actuator_ctrllimited[ph.actuator_ids, None].astype(bool),
                    ph.model.actuator_ctrlrange[ph.actuator_ids],
                    [-np.inf, np.inf],
                )
                for ph in physics
            ]
        )
        # What each thruster is told to give, saturated (each physics' control as it is), and
        # its factor on it (1: whole).
        self._command = np.array([ph.data.ctrl[ph.actuator_ids] for ph in physics])
        self._factor = np.ones_like(self._command)

    # --- commands and inputs ---------------------------------------------------------------
    def set_commands(self, f_cmd: np.ndarray) -> None:
        """Command the thrusts (N, K), N, held over the next steps; each saturates at its
        thruster's range, then its thrust factor scales it. The thrust acting follows with the
        thruster's lag."""
        self._command = self._saturated(self._per_thruster(f_cmd, "f_cmd"))
        for ph, f, c in zip(self.physics, self._factor, self._command, strict=True):
            ph.set_thrust(f * c)

    def set_thrusts(self, thrust_N: np.ndarray, which: np.ndarray) -> None:
        """Set the thrusts (N, K) of the vehicles `which` (N,, bool): their commands and
        their lags' states (the thrust acting now: what each thruster is told, its factor
        applied, so that it holds), then a forward pass (what `PythonPlant.set_propellers` is
        for propellers)."""
        rows = self._saturated(self._per_thruster(thrust_N, "thrust_N"))
        for i, (ph, w) in enumerate(zip(self.physics, which, strict=True)):
            if w:
                self._command[i] = rows[i]
                ph.set_thrust_state(self._factor[i] * rows[i])
                ph.forward()

    def set_propellers(self, thrust_N: np.ndarray, which: np.ndarray) -> None:
        """`set_thrusts`, under the name the loop gives setting what the actuators do now
        (sim/world/plant.py's `Plant` protocol)."""
        self.set_thrusts(thrust_N, which)

    def propeller_speeds(self) -> np.ndarray:
        """`thrusts()`: what the loop logs of the actuators (T1..TK, N)."""
        return self.thrusts()

    def thrusts(self) -> np.ndarray:
        """(N, K) the thrust each thruster gives now (N), after saturation and the lag (what
        `PythonPlant.propeller_speeds` is for propellers)."""
        return np.array([ph.thrust() for ph in self.physics])

    def set_inputs(
        self,
        *,
        wrench: np.ndarray | None = None,
        thrust_factor: np.ndarray | None = None,
        current: np.ndarray | None = None,
    ) -> None:
        """Per-vehicle inputs held over the next steps; None leaves an input as it is.

        `wrench` (N, 6): a body-frame wrench about the body origin, FRD (N, N m).
        `thrust_factor` (N, K), each finite and in [0, 1]: the fraction of its (saturated)
        command each thruster is told, before the lag (the module docstring); it scales the
        commands held now and those to come. `current` (N, 7): the current's per-sample block
        (b (NED, m/s), its rate, the sample's start time): the current b + rate (t - t0) at
        every depth (all zero: still water). Every input is checked before any is applied."""
        N = self.nsim
        factor = (
            None if thrust_factor is None else checked_factors(thrust_factor, N, self.nthruster)
        )
        if wrench is not None:
            wrench = np.asarray(wrench, dtype=float)
            if wrench.shape != (N, 6):
                raise ValueError(f"`wrench` must have shape {(N, 6)}; got {wrench.shape}")
        if current is not None:
            current = checked_current(current, N)
        for i, ph in enumerate(self.physics):
            if wrench is not None:
                ph.external_wrench = wrench[i].copy() if np.any(wrench[i]) else None
            if current is not None:
                b, rate = current[i, _B], current[i, _RATE]
                varying = bool(np.any(rate))
                ph.current_ned = b.copy() if np.any(b) or varying else None
                ph.current_rate_ned = rate.copy() if varying else None
                ph.current_t0 = float(current[i, _T0])
            if factor is not None:
                ph.set_thrust(factor[i] * self._command[i])
        if factor is not None:
            self._factor = factor.copy()

    # --- state (stepping, placing, the clock, the sensors: PhysicsPlant's) ----------------
    def set_joint_state(self, qpos: np.ndarray, qvel: np.ndarray) -> None:
        """Place every vehicle: free-joint qpos (N, 7) and qvel (N, 6); forward after."""
        self.place(np.arange(self.nsim), qpos, qvel)

    def _saturated(self, f: np.ndarray) -> np.ndarray:
        return np.minimum(np.maximum(f, self.thrust_limits[..., 0]), self.thrust_limits[..., 1])

    def _per_thruster(self, values: np.ndarray, name: str) -> np.ndarray:
        values = np.asarray(values, dtype=float)
        if values.shape != (self.nsim, self.nthruster):
            raise ValueError(
                f"`{name}` must have shape {(self.nsim, self.nthruster)}; got {values.shape}"
            )
        return values
