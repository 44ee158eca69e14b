"""The native plugin `auvsim.fossen`: a `fossen`-family vehicle stepped by plain `mj_step`.

The plugin (C: sim/world/native/fossen_plugin.c, in the library of `auvsim.hydrodynamics`,
which sim/world/plugin.py::load_library loads) runs Fossen's matrix model in its native form
(sim/dynamics/native/fossen.c) at MuJoCo's passive stage with the exact added-mass
injection of sim/world/fossen_physics.py::FossenPhysics, so that a configured model simulates
the vehicle as FossenPhysics does with no Python callback. `add_fossen` writes its
configuration into an `MjSpec`:

- the numeric `auvsim_fossen.block`: the law's block (sim/world/fossen_native.py::pack of the
  vehicle's FossenModel and the FossenTerms switches: its formulation, hull terms, thrusters,
  fins and propellers). The plugin reads it at every call and rebuilds its law when the
  values change;
- the numeric `auvsim_fossen.time_constants_s` (K): each actuator's first-order lag (a
  thruster's) or servo (a fin's, a propeller's);
- the plugin instance, with attributes `body`, `actuators` (the actuators in the vehicle's
  order: thrusters, fins, propellers) and `userdata` (the first slot of the input block
  `USERDATA`);
- `nuserdata` large enough for that block.

The inputs: each actuator's `ctrl` is its command, each in its unit (`set_thrust`): a
thruster's the thrust it is told to give (N, within its control range; `set_command` through
its curve), a fin's its angle (rad), a propeller's its speed (rev/s), not clipped (their
servos clamp their positions). The userdata block holds a body-frame wrench that sees the
added mass (`set_wrench`) and a uniform NED current b + rate (t - t0) (`set_current`). The
actuators' state is the plugin state: what each acts with at a time (`lag_state`,
`set_thrust_state`, `set_time`), moved to each step's end by the plugin itself.
"""

from __future__ import annotations

import itertools
import textwrap
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from sim.dynamics.current import INPUT_SIZE
from sim.dynamics.fossen import ALL_TERMS, FossenTerms
from sim.dynamics.fossen_data import FossenVehicle
from sim.errors import InputError, one_line
from sim.world.fossen_native import actuator_limits, pack
from sim.world.fossen_physics import servo_positions_mixed, thrust_actuators
from sim.world.plugin import load_library
from sim.world.vehicle_model import load_spec, spec_vehicle_body

PLUGIN = "auvsim.fossen"
INSTANCE = "auvsim_fossen"
BLOCK = "auvsim_fossen.block"
TIME_CONSTANTS = "auvsim_fossen.time_constants_s"
_ATTRIBUTES = ("body", "actuators", "userdata")  # fossen_plugin.c's order

# The plugin's input block in mjData.userdata, relative to its first slot: each slot's name,
# size and meaning. The one source of the layout: `python -m sim.world.fossen_plugin` writes
# it into sim/world/native/fossen_userdata.h, and a test holds the header to it.
USERDATA_SLOTS: tuple[tuple[str, int, str], ...] = (
    (
        "wrench",
        6,
        "body-frame wrench [X, Y, Z, K, M, N] (FRD, N and N m, about the body origin), added "
        "to F before M^-1, so it sees the added mass (FossenPhysics.external_wrench); zeros "
        "(the reset value) are none",
    ),
    (
        "current",
        INPUT_SIZE,
        "a uniform, irrotational current c(t) = b + rate (t - t0), the per-sample block of "
        "sim/dynamics/current.py::sample_inputs: b (NED, m/s; FossenPhysics.current_ned), its "
        "rate (NED, m/s^2; FossenPhysics.current_rate_ned) and t0 (s; "
        "FossenPhysics.current_t0), in the law's current frame; zeros (the reset value) are "
        "still water",
    ),
)
_ENDS = tuple(itertools.accumulate(size for _, size, _ in USERDATA_SLOTS))
USERDATA: dict[str, slice] = {
    name: slice(end - size, end) for (name, size, _), end in zip(USERDATA_SLOTS, _ENDS, strict=True)
}
USERDATA_SIZE = _ENDS[-1]
USERDATA_HEADER = Path(__file__).resolve().parent / "native" / "fossen_userdata.h"


# --- the configuration --------------------------------------------------------------------
def thruster_actuator_names(spec: mujoco.MjSpec, vehicle: FossenVehicle) -> tuple[str, ...]:
    """The actuator on each actuator site (thrusters, fins, propellers), in the vehicle's
    order (InputError if a site has none)."""
    on_site = {a.target: a.name for a in spec.actuators}
    missing = [s for s in vehicle.actuator_sites if s not in on_site]
    if missing:
        raise InputError(vehicle.mjcf_path, f"site.{missing[0]}", "no actuator on this site")
    return tuple(on_site[s] for s in vehicle.actuator_sites)


def add_fossen(
    spec: mujoco.MjSpec, vehicle: FossenVehicle, *, terms: FossenTerms = ALL_TERMS
) -> None:
    """Write the plugin's configuration for `vehicle` into `spec` (whose actuators are set
    up: sim/world/fossen_physics.py::thrust_actuators): the law's block with the switches
    `terms`, the lags' and servos' time constants, the instance and `nuserdata`. The input
    block goes after any userdata the spec already reserves."""
    if any(n.name in (BLOCK, TIME_CONSTANTS) for n in spec.numerics) or any(
        p.plugin_name == PLUGIN for p in spec.plugins
    ):
        raise InputError(
            vehicle.mjcf_path, PLUGIN, "the spec already has the plugin's configuration"
        )
    actuators = thruster_actuator_names(spec, vehicle)
    load_library()
    spec.add_numeric(name=BLOCK, data=pack(vehicle.model, terms).tolist())
    spec.add_numeric(name=TIME_CONSTANTS, data=vehicle.actuator_time_constants.tolist())
    offset = int(spec.nuserdata)
    spec.nuserdata = offset + USERDATA_SIZE
    spec.activate_plugin(PLUGIN)
    instance = spec.add_plugin(name=INSTANCE, plugin_name=PLUGIN, active=True)
    instance.config = {
        "body": spec_vehicle_body(spec).name,
        "actuators": " ".join(actuators),
        "userdata": str(offset),
    }


def build_fossen_model(
    vehicle: FossenVehicle,
    *,
    terms: FossenTerms = ALL_TERMS,
    edit: Callable[[mujoco.MjSpec], None] | None = None,
    plugin: bool = True,
) -> mujoco.MjModel:
    """The vehicle's MJCF with its thrust actuators set up, changed by `edit` (a basin, a
    timestep), the plugin configured, compiled: the model FossenPhysics.from_vehicle builds,
    plus the plugin. `plugin=False` compiles the same model without it (the raw MuJoCo step).
    A model the compiler or the plugin's load refuses is an InputError with its reason."""
    spec = load_spec(vehicle.mjcf_path)
    thrust_actuators(spec, vehicle)
    if edit is not None:
        edit(spec)
    if plugin:
        add_fossen(spec, vehicle, terms=terms)
    try:
        return spec.compile()
    except ValueError as exc:
        raise InputError(vehicle.mjcf_path, None, f"cannot compile: {one_line(exc)}") from None


# --- the model's layout -------------------------------------------------------------------
def has_fossen(model: mujoco.MjModel) -> bool:
    """Whether `model` has the plugin's instance."""
    return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_PLUGIN, INSTANCE) >= 0


@dataclass(frozen=True)
class Layout:
    """Where a configured model keeps the plugin's inputs and state: the actuators' ids (K,)
    in the vehicle's order, the userdata slots (absolute slices of mjData.userdata) and the
    plugin state's slice of mjData.plugin_state (K actuators' states, then their time)."""

    actuators: np.ndarray
    userdata: dict[str, slice]
    state: slice

    @property
    def K(self) -> int:
        return int(self.actuators.size)


def layout(model: mujoco.MjModel) -> Layout:
    """The plugin's `Layout` in `model` (InputError if it has no `auvsim.fossen` instance)."""
    if not has_fossen(model):
        raise InputError(None, PLUGIN, "the model has no fossen plugin instance")
    i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_PLUGIN, INSTANCE)
    # plugin_attr holds each instance's attribute values, NUL-terminated, in the plugin's
    # declared order.
    start = int(model.plugin_attradr[i])
    stop = int(model.plugin_attradr[i + 1]) if i + 1 < model.nplugin else int(model.npluginattr)
    values = bytes(model.plugin_attr[start:stop]).split(b"\0")[: len(_ATTRIBUTES)]
    config = dict(zip(_ATTRIBUTES, (v.decode() for v in values), strict=True))
    ids = [model.actuator(name).id for name in config["actuators"].split()]
    offset = int(config["userdata"])
    adr, num = int(model.plugin_stateadr[i]), int(model.plugin_statenum[i])
    return Layout(
        actuators=np.array(ids, dtype=int),
        userdata={k: slice(offset + s.start, offset + s.stop) for k, s in USERDATA.items()},
        state=slice(adr, adr + num),
    )


# --- inputs and the lag's state -------------------------------------------------------------
def _vector(values: np.ndarray, size: int, name: str) -> np.ndarray:
    out = np.asarray(values, dtype=float)
    if out.shape != (size,):
        raise ValueError(f"`{name}` must have shape ({size},); got {out.shape}")
    if not np.isfinite(out).all():
        raise ValueError(f"`{name}` must be finite; got {out.tolist()}")
    return out


def set_thrust(model: mujoco.MjModel, data: mujoco.MjData, thrust_N: np.ndarray) -> None:
    """Tell each actuator what to do ((K,), each in its unit), held over the next steps
    (FossenPhysics.set_thrust): a thruster the thrust to give (N), saturated at its
    actuator's control range; a fin its angle (rad), a propeller its speed (rev/s), not
    clipped (a control-limited one is, as MuJoCo clips it)."""
    ids = layout(model).actuators
    f = _vector(thrust_N, ids.size, "thrust_N")
    lo, hi = model.actuator_ctrlrange[ids].T
    limited = model.actuator_ctrllimited[ids].astype(bool)
    data.ctrl[ids] = np.where(limited, np.clip(f, lo, hi), f)


def set_command(
    model: mujoco.MjModel, data: mujoco.MjData, vehicle: FossenVehicle, command: np.ndarray
) -> None:
    """Normalised commands (K,) through each thruster's curve into the thrusts they ask for
    (FossenPhysics.set_command)."""
    command = _vector(command, len(vehicle.thrusters), "command")
    f = [t.curve.thrust(c) for t, c in zip(vehicle.thrusters, command, strict=True)]
    set_thrust(model, data, np.array(f, dtype=float))


def set_wrench(model: mujoco.MjModel, data: mujoco.MjData, wrench: np.ndarray) -> None:
    """The body-frame wrench (6,), FRD, N and N m about the body origin, that sees the added
    mass (FossenPhysics.external_wrench)."""
    data.userdata[layout(model).userdata["wrench"]] = _vector(wrench, 6, "wrench")


def set_current(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    v_c_ned: np.ndarray,
    rate_ned: np.ndarray | None = None,
    t0_s: float = 0.0,
) -> None:
    """The uniform, irrotational current c(t) = b + rate (t - t0): b (3,), NED, m/s
    (FossenPhysics.current_ned), its rate (3,), m/s^2 (None: constant;
    FossenPhysics.current_rate_ned) from the time t0 (s; FossenPhysics.current_t0), in the
    law's current frame; zeros are still water."""
    b = _vector(v_c_ned, 3, "v_c_ned")
    rate = np.zeros(3) if rate_ned is None else _vector(rate_ned, 3, "rate_ned")
    t0 = _vector(np.array([t0_s], dtype=float), 1, "t0_s")
    data.userdata[layout(model).userdata["current"]] = np.concatenate([b, rate, t0])


def lag_state(model: mujoco.MjModel, data: mujoco.MjData) -> tuple[np.ndarray, float]:
    """The actuators' state: what each acts with (K,) (a thrust in N, a servo's position), and
    the time (s) it acts at. After each step it is the state at the step's end and that end's
    time."""
    state = data.plugin_state[layout(model).state]
    return state[:-1].copy(), float(state[-1])


def set_thrust_state(model: mujoco.MjModel, data: mujoco.MjData, thrust_N: np.ndarray) -> None:
    """Command the actuators ((K,), each in its unit: `set_thrust`) and make those commands
    the state acting now, at the physics clock's time (FossenPhysics.set_thrust_state; a
    servo beyond its limits acts at its limit)."""
    set_thrust(model, data, thrust_N)
    lay = layout(model)
    state = data.plugin_state[lay.state]
    state[:-1] = data.ctrl[lay.actuators]
    state[-1] = data.time


def set_time(model: mujoco.MjModel, data: mujoco.MjData, t_s: float) -> None:
    """Set the physics clock to t (s) between steps, the lag's state moving with it: the
    thrust acting now stays what it was (FossenPhysics.set_time)."""
    data.time = t_s
    data.plugin_state[layout(model).state.stop - 1] = t_s


def thrust(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """(K,) what each actuator acts with at the physics clock's time, as the plugin evaluates
    it at a stage (FossenPhysics.thrust): a thruster's thrust (N), the lag's exact response to
    its held command from its state; a fin's angle (rad) or a propeller's speed (rev/s), its
    servo's clamped exact response."""
    lay = layout(model)
    f0, t0 = lag_state(model, data)
    ids = lay.actuators
    lo, hi = model.actuator_ctrlrange[ids].T
    limited = model.actuator_ctrllimited[ids].astype(bool)
    cmd = np.where(limited, np.clip(data.ctrl[ids], lo, hi), data.ctrl[ids])
    tau = model.numeric(TIME_CONSTANTS).data
    limits = actuator_limits(model.numeric(BLOCK).data)
    servo = np.isfinite(limits[:, 0])
    return servo_positions_mixed(f0, cmd, limits, tau, data.time - t0, servo)


# --- the generated header -----------------------------------------------------------------
def userdata_header() -> str:
    """The C header of the userdata layout (`USERDATA_SLOTS`): the content of
    sim/world/native/fossen_userdata.h."""
    lines = [
        "// The `auvsim.fossen` plugin's input block in mjData.userdata, relative to the",
        "// instance's `userdata` attribute. Generated from",
        "// sim/world/fossen_plugin.py::USERDATA_SLOTS by `python -m sim.world.fossen_plugin`:",
        "// do not edit (a test holds it to the Python table).",
        "",
        "#ifndef AUVSIM_FOSSEN_USERDATA_H_",
        "#define AUVSIM_FOSSEN_USERDATA_H_",
        "",
    ]
    for name, size, meaning in USERDATA_SLOTS:
        macro = f"AUVSIM_FOSSEN_USERDATA_{name.upper()}"
        lines += [f"// {line}" for line in textwrap.wrap(f"{name}: {meaning}.", 92)]
        lines += [f"#define {macro} {USERDATA[name].start}", f"#define {macro}_SIZE {size}", ""]
    lines += [
        f"#define AUVSIM_FOSSEN_USERDATA_SIZE {USERDATA_SIZE}",
        "",
        "#endif  // AUVSIM_FOSSEN_USERDATA_H_",
    ]
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    USERDATA_HEADER.write_text(userdata_header(), encoding="utf-8")
    print(USERDATA_HEADER)
