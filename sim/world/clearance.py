"""Clearance of the hull from the basin at every physics step.

`ClearanceTracker` takes the poses the plant recorded at each physics step of N vehicles
(the loop's clearance part feeds it, sim/run/parts/clearance.py) and gives the signed distance
from the `hull` geom (the capsule, not its centre) to the floor, each wall and the free
surface, in closed form against each face (vectorised numpy; tests/world/test_clearance.py
holds it to MuJoCo's `mj_geomDistance`). It records a contact event when the hull reaches a
basin geom (distance below zero, which is when MuJoCo's collision makes a contact) and when it
leaves it again. Signs: positive is clear of the geom; the surface's distance is positive
when the hull is entirely below the free surface (the surface plane's empty side is the
water, sim/world/tank.py), and minus the height of the hull's highest point above it otherwise.

`ClearanceTracker.report` turns the minima into a `ClearanceReport`: the minimum clearance to
each geom over the run, with its time and place, against the `Margins`; `sim.run.checks` runs
a scenario for it (and has the static checks, `distances_at` asking MuJoCo at one pose). What
`auvsim check` prints is `ClearanceReport.lines()`.

Sampling: per physics step (dt = 0.01 s by default: 1 cm at 1 m/s); a contact's time is the
linear interpolation of the zero crossing between two steps.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np

from sim.dynamics.surface import Capsule
from sim.events import Contact, ContactEnd, Event
from sim.world import frames
from sim.world.python_physics import AUVPhysics
from sim.world.tank import BASIN_GEOMS, FLOOR, SURFACE, WALLS, WORLD_GEOMS, Tank
from sim.world.vehicle_model import vehicle_body

# mj_geomDistance clips at this distance (m): far beyond any basin.
_DISTMAX_M = 1.0e4
# Digits kept in reports and events (times to 1e-9 s, lengths to 1e-9 m): stable JSON.
_DIGITS = 9


def rounded(x: float) -> float:
    """A length or time to the digits kept in reports."""
    return round(float(x), _DIGITS)


def _triple(v: Sequence[float]) -> tuple[float, float, float]:
    x, y, z = (rounded(float(c)) for c in v)
    return (x, y, z)


def _ned(p_mj: Sequence[float]) -> list[float]:
    return [rounded(v) for v in frames.FLIP * np.asarray(p_mj, dtype=float)]


@dataclass(frozen=True)
class _Face:
    """A basin geom's face toward the water: the NED points p with n . p + offset = 0, n the
    unit normal into the water, so n . p + offset is the signed distance of p from it."""

    name: str
    normal: np.ndarray
    offset: float


def basin_faces(tank: Tank) -> list[_Face]:
    """The faces the hull can reach, in `WORLD_GEOMS` order: the floor and the four walls of a
    basin (the inner faces of their boxes) and the free surface (whose water side is below)."""
    faces = []
    if tank.is_basin:
        faces += [
            _Face(FLOOR, np.array([0.0, 0.0, -1.0]), tank.floor_z_m),
            _Face("basin_wall_south", np.array([1.0, 0.0, 0.0]), -tank.north_min_m),
            _Face("basin_wall_north", np.array([-1.0, 0.0, 0.0]), tank.north_max_m),
            _Face("basin_wall_west", np.array([0.0, 1.0, 0.0]), -tank.east_min_m),
            _Face("basin_wall_east", np.array([0.0, -1.0, 0.0]), tank.east_max_m),
        ]
    faces.append(_Face(SURFACE, np.array([0.0, 0.0, 1.0]), -tank.surface_z_m))
    return faces


def _face_forms(ends: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """(16, 2G) the quadratic forms of a MuJoCo quaternion q (w, x, y, z), flattened as q q^T:
    column g is n_g . R_ned(q) c, column G + g is n_g . R_ned(q) h a, for the capsule with
    segment ends `ends` (2, 3) = c -+ h a (body FRD) and the faces' NED normals n_g (G, 3)."""
    centre, half = 0.5 * (ends[0] + ends[1]), 0.5 * (ends[1] - ends[0])

    def rotated(q: np.ndarray, v: np.ndarray) -> np.ndarray:
        # R_mj(q) v without normalising (homogeneous quadratic in q), for MuJoCo-frame v.
        w, x, y, z = q
        R = np.array(
            [
                [w * w + x * x - y * y - z * z, 2 * (x * y - w * z), 2 * (x * z + w * y)],
                [2 * (x * y + w * z), w * w - x * x + y * y - z * z, 2 * (y * z - w * x)],
                [2 * (x * z - w * y), 2 * (y * z + w * x), w * w - x * x - y * y + z * z],
            ]
        )
        return R @ v

    eye = np.eye(4)
    cols = []
    for v in (centre, half):
        v_mj = frames.FLIP * v
        for n in normals:
            n_mj = frames.FLIP * n  # n . R_ned v = (F n) . R_mj (F v)
            f = lambda q, n_mj=n_mj, v_mj=v_mj: float(n_mj @ rotated(q, v_mj))  # noqa: E731
            S = np.empty((4, 4))
            for i in range(4):
                S[i, i] = f(eye[i])
                for j in range(i):
                    S[i, j] = S[j, i] = 0.5 * (f(eye[i] + eye[j]) - f(eye[i]) - f(eye[j]))
            cols.append(S.reshape(16))
    return np.array(cols).T


class ClearanceTracker:
    """Signed distances from the hull capsule to the floor, the walls and the surface at every
    physics step of N vehicles, computed from their recorded poses (vectorised numpy), with
    the minima over the run and the contact events.

    The capsule's distance from a face is the smaller of its two segment ends' distances minus
    its radius: the distance MuJoCo's `mj_geomDistance` gives for the capsule against the face
    of a box that spans the basin (tests/world/test_clearance.py holds the two together). Memory is
    constant in the run's length unless `keep_series` keeps every step's distances (for a
    single run's plots and tests)."""

    def __init__(
        self,
        tank: Tank,
        capsule: Capsule,
        *,
        nsim: int,
        margins: Margins | list[Margins],
        keep_series: bool = False,
    ) -> None:
        """`margins`: one set for every vehicle, or one per vehicle."""
        self.faces = basin_faces(tank)
        self.names = [f.name for f in self.faces]
        self.nsim = nsim
        self._normals = np.array([f.normal for f in self.faces])  # (G, 3)
        self._offsets = np.array([f.offset for f in self.faces])  # (G,)
        self._ends = np.array(
            [
                capsule.centre - capsule.half_length * capsule.axis,
                capsule.centre + capsule.half_length * capsule.axis,
            ]
        )  # (2, 3) body FRD
        self._radius = float(capsule.radius)
        self._basin = np.array([n in BASIN_GEOMS for n in self.names])
        per_sim = margins if isinstance(margins, list) else [margins] * nsim
        # Per vehicle and geom: when its window starts (s) and its margin (NaN: unchecked).
        self._from = np.array([[m.for_geom(n)[1] for n in self.names] for m in per_sim])
        self._margin = np.array(
            [
                [np.nan if (v := m.for_geom(n)[0]) is None else v for n in self.names]
                for m in per_sim
            ]
        )
        G = len(self.faces)
        self.count = 0
        self.end_t = 0.0
        self.min_d = np.full((nsim, G), np.inf)
        self.min_t = np.zeros((nsim, G))
        self.min_hull = np.zeros((nsim, G, 3))
        self.min_body = np.zeros((nsim, G, 3))
        self.first_below = np.full((nsim, G), np.nan)
        # Contact state: the two previous samples, whether in contact, since when, how deep.
        self._prev = np.full((2, nsim, G), np.nan)
        self._prev_t = np.full(2, np.nan)
        self._contact = np.zeros((nsim, G), dtype=bool)
        self._contact_start = np.zeros((nsim, G))
        self._depth = np.zeros((nsim, G))
        self.events: list[list[Contact | ContactEnd]] = [[] for _ in range(nsim)]
        self._series: list[tuple[np.ndarray, np.ndarray]] | None = [] if keep_series else None
        self._from0 = self._from.copy()
        # `may_matter`'s quadratic forms and thresholds, made at its first use.
        self._quadratic: np.ndarray | None = None
        self._thresholds: tuple[np.ndarray, np.ndarray] = (np.empty(0), np.empty(0))
        self._faces_mj: tuple[np.ndarray, np.ndarray] = (np.empty(0), np.empty(0))

    def restart(
        self,
        which: np.ndarray,
        t0: float,
        pos: np.ndarray | None = None,
        R: np.ndarray | None = None,
    ) -> None:
        """Forget what the vehicles `which` (indices) did: their runs start again at time t0
        (s, the steps' clock), and their margins' windows with them. With their poses at t0
        (body-origin NED positions pos (n, 3), body-to-NED rotations R (n, 3, 3)), those are
        their runs' first sample, as a fresh tracker's first `update` makes it (a pose at
        its start is clear of every wall: no contact starts there)."""
        self.min_d[which] = np.inf
        self.min_t[which] = 0.0
        self.min_hull[which] = 0.0
        self.min_body[which] = 0.0
        self.first_below[which] = np.nan
        self._prev[:, which] = np.nan
        self._contact[which] = False
        self._contact_start[which] = 0.0
        self._depth[which] = 0.0
        self._from[which] = self._from0[which] + t0
        for i in which:
            self.events[i] = []
        if pos is not None and R is not None:
            self._first_pose(np.asarray(which), t0, pos, R)

    def _first_pose(self, which: np.ndarray, t0: float, pos: np.ndarray, R: np.ndarray) -> None:
        """The minima, margins and contact history of the vehicles `which` from their pose
        at t0 alone: `update` of that one step, on those vehicles."""
        ends = pos[:, None, None, :] + np.einsum("nsij,ej->nsei", R[:, None], self._ends)
        dist_ends = ends @ self._normals.T + self._offsets  # (n, 1, 2, G)
        nearer = np.argmin(dist_ends, axis=2)  # (n, 1, G)
        near = np.take_along_axis(dist_ends, nearer[:, :, None, :], axis=2)[:, :, 0, :]
        d = (near - self._radius)[:, 0, :]  # (n, G)
        inwin = t0 >= self._from[which] - 1e-9
        G = len(self.names)
        rows = np.arange(len(which))[:, None]
        hull = ends[:, 0][rows, nearer[:, 0]] - self._radius * self._normals
        self.min_d[which] = np.where(inwin, d, np.inf)
        self.min_t[which] = np.where(inwin, t0, 0.0)
        self.min_hull[which] = np.where(inwin[..., None], hull, 0.0)
        body = np.repeat(pos[:, None, :], G, axis=1)
        self.min_body[which] = np.where(inwin[..., None], body, 0.0)
        below = inwin & (np.round(d, _DIGITS) < self._margin[which])
        self.first_below[which] = np.where(below, t0, np.nan)
        self._prev[0, which], self._prev[1, which] = np.nan, d

    def below_margin_at(self, run_time: np.ndarray, qpos: np.ndarray) -> np.ndarray:
        """(N,) bool: whether each vehicle's hull, at the free-joint poses qpos (N, 7)
        (MuJoCo's) and the times run_time (N,) in its run, is nearer than its margin to a
        face whose margin window has begun: the comparison `update` makes at every step, of
        this pose alone and without its bookkeeping (an environment's per-sample penalty)."""
        pos = frames.FLIP * qpos[:, :3]
        R = frames.rotation_ned_from_mj(frames.rotation_mj_from_quat(qpos[:, 3:7]))
        ends = pos[:, None, :] + np.einsum("nij,ej->nei", R, self._ends)  # (N, 2, 3)
        d = (ends @ self._normals.T + self._offsets).min(axis=1) - self._radius  # (N, G)
        inwin = run_time[:, None] >= self._from0 - 1e-9
        with np.errstate(invalid="ignore"):  # an unchecked face's margin is NaN: never below
            below = np.round(d, _DIGITS) < self._margin
        return (inwin & below).any(axis=1)

    def may_matter(self, t: np.ndarray, qpos: np.ndarray, valid: np.ndarray) -> bool:
        """Whether steps at times t (S,) with free-joint poses qpos (N, S, 7) (MuJoCo's;
        `valid` (N, S): the steps taken) may start a contact or break a margin within its
        window: the clearances `update` would find, without its bookkeeping. False means
        that, fed to `update`, they would change neither `in_contact` (unless a vehicle is in
        contact now), `margin_broken` nor the events."""
        if self._quadratic is None:
            self._quadratic = _face_forms(self._ends, self._normals)
            # What a step must stay above (-inf: anything): in a geom's window its margin and
            # zero for the walls and the floor, outside it zero for those only; the slack
            # covers the rounding `update` compares at.
            zero = np.where(self._basin, 0.0, -np.inf)
            inside = np.fmax(np.nan_to_num(self._margin, nan=-np.inf), zero)
            self._thresholds = (inside + 1e-6, np.broadcast_to(zero + 1e-6, inside.shape))
            # The faces in MuJoCo's world frame, the capsule's radius taken off their offsets.
            self._faces_mj = ((self._normals * frames.FLIP).T, self._offsets - self._radius)
        # The capsule's ends are c -+ h a (body): a face's distance from the nearer one is
        # n . p + offset + n . R c - |n . R h a|, each n . R v a quadratic form of the unit q
        # (MuJoCo keeps free-joint quaternions normalised).
        q = qpos[..., 3:7]
        outer = (q[..., :, None] * q[..., None, :]).reshape(*q.shape[:-1], 16)
        forms = outer @ self._quadratic
        G = len(self.names)
        normals, offsets = self._faces_mj
        d = qpos[..., :3] @ normals + offsets + forms[..., :G] - np.abs(forms[..., G:])
        inside, outside = self._thresholds
        inwin = t[None, :, None] >= self._from[:, None, :] - 1e-9
        hit = (d <= np.where(inwin, inside[:, None, :], outside[:, None, :])) & valid[..., None]
        return bool(np.count_nonzero(hit))

    @property
    def in_contact(self) -> np.ndarray:
        """(N,) bool: the hull touches a wall or the floor after the last step recorded."""
        return self._contact.any(axis=1)

    @property
    def margin_broken(self) -> np.ndarray:
        """(N,) bool: a clearance has been below its margin (within its window)."""
        return ~np.isnan(self.first_below).all(axis=1)

    def update(self, t: np.ndarray, pos: np.ndarray, R: np.ndarray, valid: np.ndarray) -> None:
        """Record steps: times t (S,), body-origin NED positions pos (N, S, 3), body-to-NED
        rotations R (N, S, 3, 3); `valid` (N, S) is False for steps a vehicle did not take
        (it diverged), which are ignored."""
        ends = pos[:, :, None, :] + np.einsum("nsij,ej->nsei", R, self._ends)  # (N, S, 2, 3)
        dist_ends = ends @ self._normals.T + self._offsets  # (N, S, 2, G)
        which = np.argmin(dist_ends, axis=2)  # (N, S, G): the nearer segment end
        near = np.take_along_axis(dist_ends, which[:, :, None, :], axis=2)[:, :, 0, :]
        d = np.where(valid[..., None], near - self._radius, np.nan)  # (N, S, G)
        S = t.shape[0]
        if self._series is not None:
            self._series.append((t.copy(), d.copy()))
        inwin = t[None, :, None] >= self._from[:, None, :] - 1e-9  # (N, S, G)
        cand = np.where(inwin & ~np.isnan(d), d, np.inf)
        k = np.argmin(cand, axis=1)  # (N, G)
        best = np.take_along_axis(cand, k[:, None, :], axis=1)[:, 0, :]
        better = best < self.min_d
        if better.any():
            n_i, g_i = np.nonzero(better)
            s_i = k[n_i, g_i]
            e_i = which[n_i, s_i, g_i]
            self.min_d[n_i, g_i] = best[n_i, g_i]
            self.min_t[n_i, g_i] = t[s_i]
            self.min_hull[n_i, g_i] = ends[n_i, s_i, e_i] - self._radius * self._normals[g_i]
            self.min_body[n_i, g_i] = pos[n_i, s_i]
        # Compared at the precision reports keep, so that a margin met exactly passes.
        below = inwin & (np.round(d, _DIGITS) < self._margin[:, None, :])
        fresh = np.isnan(self.first_below) & below.any(axis=1)
        if fresh.any():
            first = np.argmax(below, axis=1)
            self.first_below[fresh] = t[first][fresh]
        # Contacts: only a step below zero, or a vehicle in contact, needs the step loop.
        hit = (d < 0.0) & self._basin
        if hit.any() or self._contact.any():
            for s in range(S):
                self._contacts(t[s], d[:, s, :], ends[:, s], pos[:, s], which[:, s])
                self._push(t[s], d[:, s, :])
        else:
            for s in range(max(0, S - 2), S):
                self._push(t[s], d[:, s, :])
        self.count += S
        self.end_t = float(t[-1])

    def _push(self, t: float, d: np.ndarray) -> None:
        self._prev[0], self._prev[1] = self._prev[1], d
        self._prev_t[0], self._prev_t[1] = self._prev_t[1], t

    def _contacts(self, t, d, ends, pos, which) -> None:
        starts = (~self._contact) & (d < 0.0) & self._basin
        for n, g in zip(*np.nonzero(starts), strict=True):
            now, before, older = d[n, g], self._prev[1, n, g], self._prev[0, n, g]
            t1, t0 = self._prev_t[1], self._prev_t[0]
            t_hit, speed = t, 0.0
            if not np.isnan(before):
                dt = t - t1
                if before > now and dt > 0:
                    t_hit = t1 + dt * before / (before - now)
                    speed = (before - now) / dt
                if not np.isnan(older) and t1 > t0:
                    # The closing speed before the contact acted (it brakes this step).
                    speed = (older - before) / (t1 - t0)
            self._contact[n, g] = True
            self._contact_start[n, g] = t_hit
            self._depth[n, g] = -now
            end = ends[n, which[n, g]]
            normal = self._normals[g]
            hull_point = end - self._radius * normal
            face_point = end - (end @ normal + self._offsets[g]) * normal
            name = self.names[g]
            self.events[n].append(
                Contact(
                    t_s=rounded(t_hit),
                    what=f"hull hits the {BASIN_GEOMS[name]}",
                    geom=name,
                    position=_triple(0.5 * (hull_point + face_point)),
                    vehicle_position=_triple(pos[n]),
                    approach_speed_mps=rounded(speed),
                )
            )
        inside = self._contact & ~starts
        self._depth = np.where(inside, np.maximum(self._depth, -np.nan_to_num(d)), self._depth)
        ends_now = inside & (d >= 0.0)
        for n, g in zip(*np.nonzero(ends_now), strict=True):
            self._contact[n, g] = False
            name = self.names[g]
            self.events[n].append(
                ContactEnd(
                    t_s=rounded(t),
                    what=f"hull leaves the {BASIN_GEOMS[name]}",
                    geom=name,
                    duration_s=rounded(t - self._contact_start[n, g]),
                    max_penetration_m=rounded(self._depth[n, g]),
                )
            )

    def series(self, name: str, sim: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """(t, clearance) of one geom over the recorded steps of one vehicle (`keep_series`)."""
        if self._series is None:
            raise ValueError("this tracker kept no series (keep_series=False)")
        g = self.names.index(name)
        t = np.concatenate([c[0] for c in self._series])
        d = np.concatenate([c[1][sim, :, g] for c in self._series])
        return t, d

    def report(
        self,
        sim: int,
        *,
        scenario: str,
        path: str,
        tank: Tank,
        dt_s: float,
        status: str = "ok",
        message: str = "",
    ) -> ClearanceReport:
        """One vehicle's minimum clearances against the margins."""
        rows = []
        for g, name in enumerate(self.names):
            if not np.isfinite(self.min_d[sim, g]):
                continue  # the window began after the run ended
            normal = self._normals[g]
            hull = self.min_hull[sim, g]
            margin = None if np.isnan(self._margin[sim, g]) else float(self._margin[sim, g])
            first = self.first_below[sim, g]
            rows.append(
                Clearance(
                    geom=name,
                    label=WORLD_GEOMS[name],
                    min_m=float(self.min_d[sim, g]),
                    t_s=float(self.min_t[sim, g]),
                    hull_point=[rounded(v) for v in hull],
                    geom_point=[rounded(v) for v in hull - self.min_d[sim, g] * normal],
                    vehicle_position=[rounded(v) for v in self.min_body[sim, g]],
                    margin_m=margin,
                    window_s=(float(self._from[sim, g]), self.end_t),
                    first_below_s=None if np.isnan(first) else float(first),
                )
            )
        return ClearanceReport(
            scenario=scenario,
            path=path,
            mode="run",
            tank=tank.describe(),
            clearances=rows,
            events=list(self.events[sim]),
            status=status,
            message=message,
            sample=(
                f"hull capsule to each face of the basin at every physics step "
                f"(dt = {dt_s:g} s, {self.count} samples)"
            ),
            log=self if self._series is not None else None,
            sim=sim,
        )


# --- the report ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class Clearance:
    """The minimum clearance from the hull to one geom over a time window, where and when."""

    geom: str
    label: str
    min_m: float
    t_s: float
    hull_point: list[float]  # NED, the hull's closest point
    geom_point: list[float]  # NED, the geom's closest point
    vehicle_position: list[float]  # NED, the body origin at that time
    margin_m: float | None
    window_s: tuple[float, float]
    first_below_s: float | None = None  # first time under the margin

    @property
    def ok(self) -> bool:
        return self.margin_m is None or rounded(self.min_m) >= self.margin_m

    def as_dict(self) -> dict[str, Any]:
        return {
            "geom": self.geom,
            "label": self.label,
            "min_m": rounded(self.min_m),
            "t_s": rounded(self.t_s),
            "hull_point": self.hull_point,
            "geom_point": self.geom_point,
            "vehicle_position": self.vehicle_position,
            "margin_m": self.margin_m,
            "window_s": [rounded(self.window_s[0]), rounded(self.window_s[1])],
            "first_below_s": None if self.first_below_s is None else rounded(self.first_below_s),
            "ok": self.ok,
        }


@dataclass(frozen=True)
class StaticItem:
    """One static check: a pose the scenario implies, one geom, its clearance and margin."""

    what: str
    key: str
    geom: str
    clearance_m: float
    margin_m: float
    position: list[float]

    @property
    def ok(self) -> bool:
        return rounded(self.clearance_m) >= self.margin_m

    def as_dict(self) -> dict[str, Any]:
        return {
            "what": self.what,
            "key": self.key,
            "geom": self.geom,
            "clearance_m": rounded(self.clearance_m),
            "margin_m": self.margin_m,
            "position": self.position,
            "ok": self.ok,
        }


@dataclass
class ClearanceReport:
    """What `auvsim check` reports; `passed` is every margin holding (and no divergence)."""

    scenario: str
    path: str
    mode: str  # "run" or "static"
    tank: str
    clearances: list[Clearance] = field(default_factory=list)
    static: list[StaticItem] = field(default_factory=list)
    events: list[Event] = field(default_factory=list)
    status: str = "ok"
    message: str = ""
    sample: str = ""
    # The per-step distances behind a run's report (None for a static check or a batch run).
    log: ClearanceTracker | None = field(default=None, repr=False, compare=False)
    sim: int = 0
    # What `auvsim check` adds to a report (sim.api.check_scenario, static_check): the
    # overrides the scenario was given (`--set`, `--duration`: a table as a variant file holds
    # it) and the vehicle's sanity warnings (sim/world/vehicle_sanity.py), as a run's summary
    # has them. A run's own report leaves both empty.
    overrides: dict[str, Any] = field(default_factory=dict)
    warnings: list[dict[str, Any]] = field(default_factory=list)

    def series(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """(t, clearance) of one geom over the run's recorded steps."""
        if self.log is None:
            raise ValueError("this report kept no time series")
        return self.log.series(name, self.sim)

    @property
    def violations(self) -> list[Clearance | StaticItem]:
        return [c for c in (*self.clearances, *self.static) if not c.ok]

    @property
    def passed(self) -> bool:
        return not self.violations and self.status == "ok"

    def clearance(self, geom: str) -> Clearance:
        for c in self.clearances:
            if c.geom == geom:
                return c
        raise KeyError(geom)

    def as_dict(self) -> dict[str, Any]:
        return {
            "scenario": self.scenario,
            "mode": self.mode,
            "tank": self.tank,
            "sample": self.sample,
            "passed": self.passed,
            "status": self.status,
            "clearances": [c.as_dict() for c in self.clearances],
            "static": [s.as_dict() for s in self.static],
            "contacts": [e.as_json() for e in self.events if isinstance(e, Contact | ContactEnd)],
            **({"overrides": self.overrides} if self.overrides else {}),
            **({"warnings": self.warnings} if self.warnings else {}),
        }

    def lines(self) -> list[str]:
        """The report as printed by `auvsim check`."""
        out = [f"{self.scenario}: clearance check ({self.mode}), {self.tank}"]
        if self.sample:
            out.append(f"  {self.sample}")
        for c in self.clearances:
            margin = "not checked" if c.margin_m is None else f"margin {c.margin_m:g} m"
            window = "" if c.window_s[0] <= 0 else f" (from {c.window_s[0]:g} s)"
            x, y, z = c.hull_point
            out.append(
                f"  {'ok  ' if c.ok else 'FAIL'} {c.geom:<17} min {c.min_m:+8.3f} m at "
                f"t = {c.t_s:6.2f} s, hull point (x {x:.2f}, y {y:.2f}, Z {z:.2f}) m; "
                f"{margin}{window}"
            )
        for s in self.static:
            x, y, z = s.position
            out.append(
                f"  {'ok  ' if s.ok else 'FAIL'} {s.what} [{s.key}]: {s.geom} clearance "
                f"{s.clearance_m:+.3f} m, margin {s.margin_m:g} m (vehicle at x {x:.2f}, "
                f"y {y:.2f}, Z {z:.2f} m)"
            )
        contacts = [e for e in self.events if isinstance(e, Contact)]
        for e in contacts:
            x, y, z = e.position
            out.append(
                f"  contact: hull hits the {BASIN_GEOMS.get(e.geom, e.geom)} "
                f"({e.geom}) at t = {e.t_s:.2f} s at (x {x:.2f}, y {y:.2f}, Z {z:.2f}) m, "
                f"approach speed {e.approach_speed_mps:.3f} m/s"
            )
        if self.mode == "run" and not contacts:
            out.append("  contacts: none")
        for v in self.violations:
            out.append("  " + _violation_text(v))
        if self.status != "ok":
            out.append(f"  run {self.status}: {self.message}")
        for w in self.warnings:
            out.append(f"  warning: {w['message']}")
        out.append("PASS" if self.passed else "FAIL")
        return out


def _violation_text(v: Clearance | StaticItem) -> str:
    if isinstance(v, Clearance):
        assert v.margin_m is not None
        when = f"at t = {v.t_s:.2f} s"
        if v.first_below_s is not None:
            when += f" (below the margin from t = {v.first_below_s:.2f} s)"
        return (
            f"violated: {v.geom} ({v.label}) clearance {v.min_m:+.3f} m {when} is "
            f"{v.margin_m - v.min_m:.3f} m short of the {v.margin_m:g} m margin"
        )
    return (
        f"violated: {v.what} [{v.key}]: {v.geom} clearance {v.clearance_m:+.3f} m is "
        f"{v.margin_m - v.clearance_m:.3f} m short of the {v.margin_m:g} m margin"
    )


@dataclass(frozen=True)
class Margins:
    """The clearances a run must keep (m): to every wall, to the floor, and under the surface
    from `surface_from_s` on (None: the surface is not checked)."""

    wall_m: float = 0.0
    floor_m: float = 0.0
    surface_m: float | None = None
    surface_from_s: float = 0.0

    def for_geom(self, geom: str) -> tuple[float | None, float]:
        """(margin (m) or None, the time from which it applies) of one geom."""
        if geom == SURFACE:
            return self.surface_m, self.surface_from_s
        if geom in WALLS:
            return self.wall_m, 0.0
        return self.floor_m, 0.0


def distances_at(
    model: mujoco.MjModel | AUVPhysics,
    eta: np.ndarray,
    names: Sequence[str],
    *,
    scratch: mujoco.MjData | None = None,
) -> dict[str, tuple[float, np.ndarray]]:
    """Signed distance (and fromto, MuJoCo frame) from the hull to each named geom with the
    vehicle placed at `eta` (NED, rad), in a scratch `MjData` of the model (or of a physics'
    model: its own state is not touched); `scratch` is one to reuse."""
    m = model.model if isinstance(model, AUVPhysics) else model
    d = scratch if scratch is not None else mujoco.MjData(m)
    adr = int(m.jnt_qposadr[m.body_jntadr[vehicle_body(m)]])
    d.qpos[adr : adr + 7] = frames.qpos_from_eta(np.asarray(eta, dtype=float))
    mujoco.mj_kinematics(m, d)
    hull = m.geom("hull").id
    out = {}
    for name in names:
        ft = np.zeros(6)
        dist = mujoco.mj_geomDistance(m, d, hull, m.geom(name).id, _DISTMAX_M, ft)
        out[name] = (float(dist), ft)
    return out
