"""The native C form of Fossen's matrix model (sim/dynamics/native/fossen.c), called through
ctypes from the plugin's own library, beside its readable Python form sim/dynamics/fossen.py
(with the slender hull's terms, sim/dynamics/fossen_hull.py, and the fins and propellers,
sim/dynamics/fossen_actuators.py).

`pack` lays a `FossenModel` and its `FossenTerms` out as the flat block of doubles the C form
reads (its layout: sim/dynamics/native/fossen.h, the `AUVSIM_FOSSEN_*` offsets); `NativeFossen`
builds the C law from it once (M_RB, T, M and M's Cholesky factor, the hull's and actuators'
parameters) and evaluates each term and the accelerations of one vehicle through it;
tests/world/test_fossen_native.py holds the two forms together. The same block configures the
`auvsim.fossen` plugin, which runs this law in plain MuJoCo (sim/world/fossen_plugin.py,
sim/world/native/fossen_plugin.c).
"""

from __future__ import annotations

import ctypes
import functools

import numpy as np

from sim.dynamics.fossen import ALL_TERMS, FossenModel, FossenTerms
from sim.dynamics.fossen_actuators import Fin, Propeller
from sim.dynamics.fossen_hull import HullTerms
from sim.dynamics.hydro import Water
from sim.world.plugin import load_library

# The block's fixed part (fossen.h): FossenModel's fields in order, the FossenTerms switches,
# the counts of fins, propellers and cross-flow stations, the actuators' rho, the hull
# terms' parameters, then switches only (the low-speed damping's faded entries, the zeroed
# C_A entries, which hull terms are on, the formulation). Each entry: name, number of
# doubles. Then the variable part: the K_T thrusters' positions and axes (6 K_T), each fin
# (FIN_FIELDS), each propeller (PROPELLER_FIELDS), the S stations.
BLOCK_FIELDS: tuple[tuple[str, int], ...] = (
    ("K", 1),
    ("mass_kg", 1),
    ("inertia_kg_m2", 9),
    ("r_G_m", 3),
    ("r_B_m", 3),
    ("weight_N", 1),
    ("buoyancy_N", 1),
    ("M_A", 36),
    ("D_linear", 36),
    ("D_quadratic", 36),
    ("terms", 5),
    ("fins", 1),
    ("propellers", 1),
    ("stations", 1),
    ("rho", 1),
    ("lift_drag", 5),  # span_m, area_m2, CD_0, oswald, rho
    ("cross_flow", 4),  # draft_m, Cd_2D, strip_m, rho
    ("low_speed_damping", 7),  # diagonal (6), fade_rate_s_per_m
    ("low_speed_faded", 6),
    ("zeroed_added_mass_coriolis", 36),  # C_A's entries, row-major: 1 zeroed
    ("hull", 3),  # HULL_ORDER, each 0 or 1
    ("formulation", 2),  # "relative" rigid-body velocity, "heading" current frame
)
BLOCK_FIXED = sum(size for _, size in BLOCK_FIELDS)  # fossen.h's AUVSIM_FOSSEN_THRUSTERS
# FossenTerms' fields in the block's order (fossen.h's FossenTerms).
TERM_ORDER = ("coriolis", "added_mass_coriolis", "damping", "restoring", "thrust")
HULL_ORDER = ("lift_drag", "cross_flow", "low_speed_damping")
# One fin's and one propeller's doubles (fossen.h's FIN_SIZE, PROPELLER_SIZE), in order.
FIN_FIELDS = ("position_m", 3), ("axis", 3), ("area_m2", 1), ("lift_slope", 1)
FIN_FIELDS += (("drag_slope", 1), ("limit_rad", 1))
PROPELLER_FIELDS = ("position_m", 3), ("axis", 3), ("diameter_m", 1), ("KT_0", 1), ("KT_J", 1)
PROPELLER_FIELDS += (("KQ_0", 1), ("KQ_J", 1), ("wake_fraction", 1), ("thrust_deduction", 1))
PROPELLER_FIELDS += (("torque_share", 1), ("ground", 1), ("speed_min", 1), ("speed_max", 1))
FIN_SIZE = sum(size for _, size in FIN_FIELDS)
PROPELLER_SIZE = sum(size for _, size in PROPELLER_FIELDS)

# fossen.h's status codes of auvsim_fossen_law.
_STATUS = {
    1: "the block's size does not match its thruster count K",
    2: "a value of the block is not finite",
    3: "a switch is neither 0 nor 1",
    4: "M = M_RB + M_A is not exactly symmetric (its Cholesky factor would not be M's)",
    5: "M = M_RB + M_A is not positive definite",
    6: "no memory for the law",
    7: "more fins, propellers or cross-flow stations than the native law holds",
}

_P = ctypes.c_void_p  # a double array, or None for C's NULL


def offset(field: str) -> int:
    """Where a field of the block's fixed part starts (`BLOCK_FIELDS`)."""
    at = 0
    for name, size in BLOCK_FIELDS:
        if name == field:
            return at
        at += size
    raise KeyError(field)


def block_size(K: int, fins: int = 0, propellers: int = 0, stations: int = 0) -> int:
    """The number of doubles of the block of a model with K thrusters, `fins` fins,
    `propellers` propellers and `stations` cross-flow stations."""
    return BLOCK_FIXED + 6 * K + FIN_SIZE * fins + PROPELLER_SIZE * propellers + stations


def block_counts(block: np.ndarray) -> tuple[int, int, int, int]:
    """(K_T, F, P, S): the thrusters, fins, propellers and stations a block says it has."""
    return tuple(int(block[offset(name)]) for name in ("K", "fins", "propellers", "stations"))


def actuator_geometry(block: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(positions (K, 3), axes (K, 3)) of a block's K = K_T + F + P actuators, in the model's
    order (thrusters, fins, propellers): what the MJCF's sites fix."""
    K_T, F, P, _ = block_counts(block)
    b = np.asarray(block, dtype=float)
    at = BLOCK_FIXED
    positions = [b[at : at + 3 * K_T].reshape(K_T, 3)]
    axes = [b[at + 3 * K_T : at + 6 * K_T].reshape(K_T, 3)]
    at += 6 * K_T
    for count, size in ((F, FIN_SIZE), (P, PROPELLER_SIZE)):
        records = b[at : at + size * count].reshape(count, size)
        positions.append(records[:, :3])
        axes.append(records[:, 3:6])
        at += size * count
    return np.concatenate(positions), np.concatenate(axes)


def actuator_limits(block: np.ndarray) -> np.ndarray:
    """(K, 2) the range each actuator's state is clamped to where it acts, as the C law reads
    it from a block: a fin's angle limit, a propeller's speeds; a thruster's (-inf, inf) (its
    command saturates at its actuator's control range instead)."""
    K_T, F, P, _ = block_counts(block)
    b = np.asarray(block, dtype=float)
    rows = [np.tile([-np.inf, np.inf], (K_T, 1))]
    at = BLOCK_FIXED + 6 * K_T
    fins = b[at : at + FIN_SIZE * F].reshape(F, FIN_SIZE)
    limit = fins[:, FIN_SIZE - 1]
    rows.append(np.column_stack([-limit, limit]))
    at += FIN_SIZE * F
    props = b[at : at + PROPELLER_SIZE * P].reshape(P, PROPELLER_SIZE)
    rows.append(props[:, PROPELLER_SIZE - 2 :])
    return np.concatenate(rows).reshape(-1, 2)


def _fin_record(fin: Fin) -> list[float]:
    return [
        *_shaped(fin.position_m, (3,), f"fin {fin.name} position_m"),
        *_shaped(fin.axis, (3,), f"fin {fin.name} axis"),
        fin.area_m2,
        fin.lift_slope,
        fin.drag_slope,
        fin.limit_rad,
    ]


def _propeller_record(p: Propeller) -> list[float]:
    lo, hi = p.speed_limits_rps
    return [
        *_shaped(p.position_m, (3,), f"propeller {p.name} position_m"),
        *_shaped(p.axis, (3,), f"propeller {p.name} axis"),
        p.diameter_m,
        p.KT_0,
        p.KT_J,
        p.KQ_0,
        p.KQ_J,
        p.wake_fraction,
        p.thrust_deduction,
        p.torque_share,
        float(p.advance_speed == "ground"),
        lo,
        hi,
    ]


def _hull_parts(hull: HullTerms) -> tuple[list[np.ndarray], np.ndarray]:
    """The hull terms' fixed-part entries (lift_drag .. low_speed_faded) and the stations."""
    ld, cf, low = hull.lift_drag, hull.cross_flow, hull.low_speed_damping
    lift = np.zeros(5)
    if ld is not None:
        lift = np.array([ld.span_m, ld.area_m2, ld.CD_0, ld.oswald, ld.rho])
    cross = np.zeros(4) if cf is None else np.array([cf.draft_m, cf.Cd_2D, cf.strip_m, cf.rho])
    stations = np.zeros(0) if cf is None else np.asarray(cf.stations_m, dtype=float).ravel()
    if low is None:
        damping, faded = np.zeros(7), np.zeros(6)
    else:
        damping = np.append(_shaped(low.diagonal, (6,), "diagonal"), low.fade_rate_s_per_m)
        faded = _shaped(low.faded, (6,), "faded").astype(bool).astype(float)
    return [lift, cross, damping, faded], stations


def pack(model: FossenModel, terms: FossenTerms = ALL_TERMS) -> np.ndarray:
    """The block (block_size(K_T, F, P, S),) of doubles of `model` with the switches `terms`:
    K_T, FossenModel's fields in order (matrices row-major), the five switches (0 or 1, in
    TERM_ORDER), then the rest of `BLOCK_FIELDS`, the thrusters' positions (K_T, 3) and axes
    (K_T, 3), each fin's and each propeller's record, the cross-flow stations. A model with
    neither hull terms nor fins nor propellers (the BlueROV2 Heavy) has zeros there. Raises
    ValueError on arrays of the wrong shape."""
    K = model.thrusters
    hull, stations = _hull_parts(model.hull)
    zeroed = np.zeros((6, 6))
    for i, j in model.formulation.zeroed_added_mass_coriolis:
        zeroed[i, j] = 1.0
    on = [getattr(model.hull, name) is not None for name in HULL_ORDER]
    form = model.formulation
    parts = [
        np.array([K, model.mass_kg], dtype=float),
        _shaped(model.inertia_kg_m2, (3, 3), "inertia_kg_m2"),
        _shaped(model.r_G_m, (3,), "r_G_m"),
        _shaped(model.r_B_m, (3,), "r_B_m"),
        np.array([model.weight_N, model.buoyancy_N], dtype=float),
        _shaped(model.M_A, (6, 6), "M_A"),
        _shaped(model.D_linear, (6, 6), "D_linear"),
        _shaped(model.D_quadratic, (6, 6), "D_quadratic"),
        np.array([float(getattr(terms, name)) for name in TERM_ORDER]),
        np.array([len(model.fins), len(model.propellers), stations.size, model.rho], dtype=float),
        *hull,
        zeroed,
        np.array(on, dtype=float),
        np.array(
            [form.rigid_body_velocity == "relative", form.current_frame == "heading"], dtype=float
        ),
        _shaped(model.thruster_positions_m, (K, 3), "thruster_positions_m"),
        _shaped(model.thruster_axes, (K, 3), "thruster_axes"),
        np.array([v for fin in model.fins for v in _fin_record(fin)], dtype=float),
        np.array([v for p in model.propellers for v in _propeller_record(p)], dtype=float),
        stations,
    ]
    return np.concatenate([p.ravel() for p in parts])


def _shaped(a: object, shape: tuple[int, ...], name: str) -> np.ndarray:
    out = np.ascontiguousarray(a, dtype=float)
    if out.shape != shape:
        raise ValueError(f"{name} has shape {out.shape}, expected {shape}")
    return out


@functools.cache
def library() -> ctypes.CDLL:
    """The plugin's library (sim/world/plugin.py::load_library, loaded into MuJoCo once), with
    the C form's entry points typed."""
    lib = ctypes.CDLL(str(load_library()))
    c_int, c_double = ctypes.c_int, ctypes.c_double
    signatures = {
        "auvsim_fossen_block_size": (c_int, [c_int]),
        "auvsim_fossen_block_size_of": (c_int, [c_int, c_int, c_int, c_int]),
        "auvsim_fossen_block_counts": (c_int, [_P, _P, c_int]),
        "auvsim_fossen_law_size": (ctypes.c_size_t, [c_int]),
        "auvsim_fossen_law": (c_int, [_P, _P, c_int]),
        "auvsim_fossen_matrices": (None, [_P, _P, _P, _P, _P]),
        "auvsim_fossen_coriolis_term": (None, [_P, _P, _P]),
        "auvsim_fossen_added_mass_coriolis": (None, [_P, _P, _P]),
        "auvsim_fossen_damping_force": (None, [_P, _P, _P]),
        "auvsim_fossen_lift_drag_force": (None, [_P, _P, _P]),
        "auvsim_fossen_cross_flow_force": (None, [_P, _P, _P]),
        "auvsim_fossen_low_speed_damping_force": (None, [_P, _P, _P]),
        "auvsim_fossen_hull_force": (None, [_P, _P, _P]),
        "auvsim_fossen_restoring_force": (None, [_P, _P, _P]),
        "auvsim_fossen_thrust_force": (None, [_P, _P, _P]),
        "auvsim_fossen_fin_force": (None, [_P, _P, _P, _P]),
        "auvsim_fossen_propeller_force": (None, [_P, _P, _P, _P, _P]),
        "auvsim_fossen_actuator_force": (None, [_P, _P, _P, _P, _P]),
        "auvsim_fossen_actuator_states": (None, [_P, _P, _P, _P, _P, _P]),
        "auvsim_fossen_servo_positions_mixed": (None, [_P, _P, _P, _P, _P, c_double]),
        "auvsim_fossen_constant_current": (None, [_P, _P, _P, _P]),
        "auvsim_fossen_heading_current": (None, [_P, _P, _P, _P, _P]),
        "auvsim_fossen_water_of": (None, [_P, _P, _P, _P, _P, _P]),
        "auvsim_fossen_generalized_force": (None, [_P, _P, _P, _P, _P, _P, _P]),
        "auvsim_fossen_accelerations": (None, [_P, _P, _P, _P, _P, _P, _P]),
        "auvsim_fossen_block_accelerations": (c_int, [_P, _P, c_int, _P, _P, _P, _P]),
    }
    for name, (restype, argtypes) in signatures.items():
        function = getattr(lib, name)
        function.restype = restype
        function.argtypes = argtypes
    return lib


def _in(a: object, size: int, name: str) -> np.ndarray:
    """A C-contiguous float64 copy of `a` with `size` elements (R (3, 3) row-major)."""
    out = np.ascontiguousarray(a, dtype=float).ravel()
    if out.size != size:
        raise ValueError(f"{name} has {out.size} values, expected {size}")
    return out


def _ptr(a: np.ndarray | None) -> int | None:
    return None if a is None else a.ctypes.data


def _check(status: int) -> None:
    if status:
        raise ValueError(f"the native Fossen law refuses the model: {_STATUS[status]}")


def _water(out: np.ndarray) -> Water:
    """fossen.h's Water (velocity (3), acceleration (3)) as sim/dynamics/hydro.py's."""
    return Water(velocity=tuple(out[:3]), acceleration=tuple(out[3:]))


def coriolis_term(M: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """C(nu) nu (6,) of the symmetric part of M (6, 6): sim/dynamics/fossen.py::coriolis_term
    in C, one vehicle."""
    out = np.zeros(6)
    M_in, nu_in = _in(M, 36, "M"), _in(nu, 6, "nu")
    library().auvsim_fossen_coriolis_term(_ptr(out), _ptr(M_in), _ptr(nu_in))
    return out


def constant_current(R: np.ndarray, nu: np.ndarray, v_c_ned: np.ndarray) -> Water:
    """The body-frame water of a constant NED current: sim/dynamics/fossen.py::constant_current
    in C, one vehicle."""
    out = np.zeros(6)
    R_in, nu_in, vc_in = _in(R, 9, "R"), _in(nu, 6, "nu"), _in(v_c_ned, 3, "v_c_ned")
    library().auvsim_fossen_constant_current(_ptr(out), _ptr(R_in), _ptr(nu_in), _ptr(vc_in))
    return _water(out)


def heading_current(
    R: np.ndarray, nu: np.ndarray, v_c_ned: np.ndarray, v_c_rate_ned: np.ndarray | None = None
) -> Water:
    """The water of a current turned by the heading alone, with its rate (None: constant):
    sim/dynamics/fossen.py::heading_current in C, one vehicle."""
    out = np.zeros(6)
    R_in, nu_in, vc_in = _in(R, 9, "R"), _in(nu, 6, "nu"), _in(v_c_ned, 3, "v_c_ned")
    rate_in = None if v_c_rate_ned is None else _in(v_c_rate_ned, 3, "v_c_rate_ned")
    library().auvsim_fossen_heading_current(
        _ptr(out), _ptr(R_in), _ptr(nu_in), _ptr(vc_in), _ptr(rate_in)
    )
    return _water(out)


def block_accelerations(
    block: np.ndarray,
    R: np.ndarray,
    nu: np.ndarray,
    f: np.ndarray | None = None,
    v_c_ned: np.ndarray | None = None,
) -> np.ndarray:
    """nu_dot (6,) straight from a block (`pack`), the C law built for this one call: f the
    actuators' states (None: none), v_c_ned a constant NED current in the block's current
    frame (None: still water)."""
    block_in = np.ascontiguousarray(block, dtype=float).ravel()
    counts = np.zeros(4, dtype=np.intc)
    lib = library()
    status = lib.auvsim_fossen_block_counts(_ptr(counts), _ptr(block_in), block_in.size)
    K = int(counts[0] + counts[1] + counts[2]) if status == 0 else 0
    out = np.zeros(6)
    R_in, nu_in = _in(R, 9, "R"), _in(nu, 6, "nu")
    f_in = None if f is None else _in(f, K, "f")
    vc_in = None if v_c_ned is None else _in(v_c_ned, 3, "v_c_ned")
    status = lib.auvsim_fossen_block_accelerations(
        _ptr(out), _ptr(block_in), block_in.size, _ptr(R_in), _ptr(nu_in), _ptr(f_in), _ptr(vc_in)
    )
    _check(status)
    return out


class NativeFossen:
    """The C law of one `FossenModel` with its `FossenTerms`, built once from `pack`'s block
    (ValueError if the C form refuses it, e.g. an M that is not symmetric positive definite).
    Its methods are sim/dynamics/fossen.py's (and fossen_hull.py's, fossen_actuators.py's)
    functions of the same names for one vehicle, with the model's parameters: R (3, 3) body
    to NED, nu and nu_r (6,), f (K,) the actuators' states in the model's order (the K_T
    thrusts in N, the F fins' angles in rad, the P propellers' speeds in rev/s)."""

    def __init__(self, model: FossenModel, terms: FossenTerms = ALL_TERMS) -> None:
        lib = library()
        self.K = model.thrusters
        self.F, self.P = len(model.fins), len(model.propellers)
        self.actuators = self.K + self.F + self.P
        self.block = pack(model, terms)
        S = block_counts(self.block)[3]
        if lib.auvsim_fossen_block_size_of(self.K, self.F, self.P, S) != self.block.size:
            raise ValueError(f"the block has {self.block.size} values, C expects another layout")
        # The law's bytes as doubles: numpy's allocation is aligned for the struct's fields.
        nbytes = lib.auvsim_fossen_law_size(self.K)
        self._law = np.zeros(-(-nbytes // 8))
        _check(lib.auvsim_fossen_law(_ptr(self._law), _ptr(self.block), self.block.size))

    def matrices(self) -> dict[str, np.ndarray]:
        """What the C law derived once: M_RB, M = M_RB + M_A, M's Cholesky factor L (M = L L^T)
        (6, 6 each) and T (6, K_T)."""
        M_RB, M, L, T = np.zeros(36), np.zeros(36), np.zeros(36), np.zeros(6 * self.K)
        library().auvsim_fossen_matrices(_ptr(self._law), _ptr(M_RB), _ptr(M), _ptr(L), _ptr(T))
        return {
            "M_RB": M_RB.reshape(6, 6),
            "M": M.reshape(6, 6),
            "M_cholesky": L.reshape(6, 6),
            "T": T.reshape(6, self.K),
        }

    def _of_velocity(self, name: str, nu_r: np.ndarray) -> np.ndarray:
        out, nu_in = np.zeros(6), _in(nu_r, 6, "nu_r")
        getattr(library(), name)(_ptr(out), _ptr(self._law), _ptr(nu_in))
        return out

    def damping_force(self, nu_r: np.ndarray) -> np.ndarray:
        """-(D_linear nu_r + D_quadratic (|nu_r| o nu_r)) (6,), N and N m."""
        return self._of_velocity("auvsim_fossen_damping_force", nu_r)

    def added_mass_coriolis(self, nu_r: np.ndarray) -> np.ndarray:
        """C_A(nu_r) nu_r (6,) with the formulation's zeroed entries (fossen.py's
        _added_mass_coriolis), N and N m."""
        return self._of_velocity("auvsim_fossen_added_mass_coriolis", nu_r)

    def lift_drag_force(self, nu_r: np.ndarray) -> np.ndarray:
        """fossen_hull.py::lift_drag_force of the model's LiftDrag (6,), N."""
        return self._of_velocity("auvsim_fossen_lift_drag_force", nu_r)

    def cross_flow_force(self, nu_r: np.ndarray) -> np.ndarray:
        """fossen_hull.py::cross_flow_force of the model's CrossFlow (6,), N and N m."""
        return self._of_velocity("auvsim_fossen_cross_flow_force", nu_r)

    def low_speed_damping_force(self, nu_r: np.ndarray) -> np.ndarray:
        """fossen_hull.py::low_speed_damping_force of the model's LowSpeedDamping (6,)."""
        return self._of_velocity("auvsim_fossen_low_speed_damping_force", nu_r)

    def hull_force(self, nu_r: np.ndarray) -> np.ndarray:
        """fossen_hull.py::hull_force: the sum of the hull terms that are on (6,)."""
        return self._of_velocity("auvsim_fossen_hull_force", nu_r)

    def restoring_force(self, R: np.ndarray) -> np.ndarray:
        """g(eta) (6,), N and N m."""
        out, R_in = np.zeros(6), _in(R, 9, "R")
        library().auvsim_fossen_restoring_force(_ptr(out), _ptr(self._law), _ptr(R_in))
        return out

    def thrust_force(self, f: np.ndarray) -> np.ndarray:
        """T f (6,) of the K_T thrusts f, N and N m."""
        out, f_in = np.zeros(6), _in(f, self.K, "f")
        library().auvsim_fossen_thrust_force(_ptr(out), _ptr(self._law), _ptr(f_in))
        return out

    def fin_force(self, delta: np.ndarray, nu_r: np.ndarray) -> np.ndarray:
        """fossen_actuators.py::fin_force of the model's fins at deflections delta (F,), rad."""
        out, d_in, nu_in = np.zeros(6), _in(delta, self.F, "delta"), _in(nu_r, 6, "nu_r")
        library().auvsim_fossen_fin_force(_ptr(out), _ptr(self._law), _ptr(d_in), _ptr(nu_in))
        return out

    def propeller_force(self, n: np.ndarray, nu: np.ndarray, nu_r: np.ndarray) -> np.ndarray:
        """fossen_actuators.py::propeller_force of the model's propellers at speeds n (P,),
        rev/s."""
        out, n_in = np.zeros(6), _in(n, self.P, "n")
        nu_in, nu_r_in = _in(nu, 6, "nu"), _in(nu_r, 6, "nu_r")
        library().auvsim_fossen_propeller_force(
            _ptr(out), _ptr(self._law), _ptr(n_in), _ptr(nu_in), _ptr(nu_r_in)
        )
        return out

    def actuator_force(self, f: np.ndarray, nu: np.ndarray, nu_r: np.ndarray) -> np.ndarray:
        """fossen.py::actuator_force: tau (6,) of all the actuators' states f (K,)."""
        out, f_in = np.zeros(6), _in(f, self.actuators, "f")
        nu_in, nu_r_in = _in(nu, 6, "nu"), _in(nu_r, 6, "nu_r")
        library().auvsim_fossen_actuator_force(
            _ptr(out), _ptr(self._law), _ptr(f_in), _ptr(nu_in), _ptr(nu_r_in)
        )
        return out

    def servo_positions_mixed(
        self, start: np.ndarray, command: np.ndarray, tau_s: np.ndarray, elapsed_s: float
    ) -> np.ndarray:
        """sim/world/fossen_physics.py::servo_positions_mixed with the law's limits (the fins'
        angles, the propellers' speeds): the actuators' states (K,) `elapsed_s` into a step
        from `start` under `command`, with time constants tau_s (K,)."""
        K = self.actuators
        out = np.zeros(K)
        s_in, c_in, t_in = _in(start, K, "start"), _in(command, K, "command"), _in(tau_s, K, "tau")
        library().auvsim_fossen_servo_positions_mixed(
            _ptr(out), _ptr(self._law), _ptr(s_in), _ptr(c_in), _ptr(t_in), float(elapsed_s)
        )
        return out

    def water_of(
        self,
        R: np.ndarray,
        nu: np.ndarray,
        v_c_ned: np.ndarray,
        v_c_rate_ned: np.ndarray | None = None,
    ) -> Water:
        """fossen.py::water_of: the water of a current v_c_ned changing at v_c_rate_ned
        (None: constant) in the model's current frame."""
        out = np.zeros(6)
        R_in, nu_in, vc_in = _in(R, 9, "R"), _in(nu, 6, "nu"), _in(v_c_ned, 3, "v_c_ned")
        rate_in = None if v_c_rate_ned is None else _in(v_c_rate_ned, 3, "v_c_rate_ned")
        library().auvsim_fossen_water_of(
            _ptr(out), _ptr(self._law), _ptr(R_in), _ptr(nu_in), _ptr(vc_in), _ptr(rate_in)
        )
        return _water(out)

    def _call(
        self,
        name: str,
        R: np.ndarray,
        nu: np.ndarray,
        f: np.ndarray | None,
        v_c_ned: np.ndarray | None,
        water: Water | None,
        wrench: np.ndarray | None,
    ) -> np.ndarray:
        if v_c_ned is not None and water is not None:
            raise ValueError("give the current as v_c_ned or as water, not both")
        if v_c_ned is not None:
            water = self.water_of(R, nu, v_c_ned)
        water_in = None
        if water is not None:
            water_in = np.concatenate(
                [
                    _in(water.velocity, 3, "water.velocity"),
                    _in(water.acceleration, 3, "water.acceleration"),
                ]
            )
        out, R_in, nu_in = np.zeros(6), _in(R, 9, "R"), _in(nu, 6, "nu")
        f_in = None if f is None else _in(f, self.actuators, "f")
        wrench_in = None if wrench is None else _in(wrench, 6, "wrench")
        getattr(library(), name)(
            _ptr(out),
            _ptr(self._law),
            _ptr(R_in),
            _ptr(nu_in),
            _ptr(f_in),
            _ptr(water_in),
            _ptr(wrench_in),
        )
        return out

    def generalized_force(
        self,
        R: np.ndarray,
        nu: np.ndarray,
        f: np.ndarray | None = None,
        *,
        v_c_ned: np.ndarray | None = None,
        water: Water | None = None,
        wrench: np.ndarray | None = None,
    ) -> np.ndarray:
        """F (6,) with M nu_dot = F; the arguments of sim/dynamics/fossen.py::generalized_force
        (the switches are the law's)."""
        return self._call("auvsim_fossen_generalized_force", R, nu, f, v_c_ned, water, wrench)

    def accelerations(
        self,
        R: np.ndarray,
        nu: np.ndarray,
        f: np.ndarray | None = None,
        *,
        v_c_ned: np.ndarray | None = None,
        water: Water | None = None,
        wrench: np.ndarray | None = None,
    ) -> np.ndarray:
        """nu_dot (6,) = M^-1 F by M's Cholesky factor; the arguments of `generalized_force`."""
        return self._call("auvsim_fossen_accelerations", R, nu, f, v_c_ned, water, wrench)
