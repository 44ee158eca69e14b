"""The one place where the paper's frames meet MuJoCo's (sim/world/frames.py): positions,
attitudes and velocities round-trip, the vectorised maps equal the single ones, MuJoCo's own
quaternion arithmetic agrees, and the body acceleration is the derivative of the body
velocity."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from sim.dynamics.kinematics import rotation_ned
from sim.world import frames


def _poses(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Random (eta, nu), pitch away from +-90 deg."""
    rng = np.random.default_rng(seed)
    eta = np.column_stack(
        [
            rng.normal(0, 10, (n, 3)),
            rng.uniform(-math.pi, math.pi, n),
            rng.uniform(-1.4, 1.4, n),
            rng.uniform(-math.pi, math.pi, n),
        ]
    )
    nu = np.column_stack([rng.normal(0, 1, (n, 3)), rng.normal(0, 0.3, (n, 3))])
    return eta, nu


def _R_mj(qpos: np.ndarray) -> np.ndarray:
    R = np.empty(9)
    mujoco.mju_quat2Mat(R, qpos[3:7] / np.linalg.norm(qpos[3:7]))
    return R.reshape(3, 3)


def test_the_two_frames_differ_by_a_half_turn_about_x():
    T = np.diag(frames.FLIP)
    assert np.linalg.det(T) == 1.0  # a proper rotation, not a reflection
    for eta, _ in zip(*_poses(20), strict=True):
        R = rotation_ned(*eta[3:])
        np.testing.assert_allclose(frames.rotation_mj_from_ned(R), T @ R @ T, atol=1e-15)
        np.testing.assert_array_equal(
            frames.rotation_ned_from_mj(frames.rotation_mj_from_ned(R)), R
        )


def test_eta_round_trips_through_qpos():
    for eta, _ in zip(*_poses(50), strict=True):
        qpos = frames.qpos_from_eta(eta)
        assert np.linalg.norm(qpos[3:]) == pytest.approx(1.0, abs=1e-15)
        # NWU: x north, y west (= -east), z up (= -depth).
        np.testing.assert_array_equal(qpos[:3], [eta[0], -eta[1], -eta[2]])
        np.testing.assert_allclose(frames.eta_from_qpos(qpos), eta, atol=1e-12)
        # MuJoCo's quaternion gives the body-to-world rotation T R_ned T.
        np.testing.assert_allclose(
            _R_mj(qpos), frames.rotation_mj_from_ned(rotation_ned(*eta[3:])), atol=1e-15
        )


def test_nu_round_trips_through_qvel():
    for eta, nu in zip(*_poses(50, seed=1), strict=True):
        R = _R_mj(frames.qpos_from_eta(eta))
        qvel = frames.qvel_from_nu(nu, R)
        np.testing.assert_allclose(frames.nu_from_qvel(qvel, R), nu, atol=1e-14)
        # The linear dofs are world-frame: the NED velocity is J1 v, flipped into NWU.
        np.testing.assert_allclose(
            qvel[:3], frames.FLIP * (rotation_ned(*eta[3:]) @ nu[:3]), atol=1e-14
        )
        np.testing.assert_array_equal(qvel[3:], frames.FLIP * nu[3:])


def test_the_batch_maps_equal_the_single_ones():
    eta, nu = _poses(40, seed=2)
    qpos = np.array([frames.qpos_from_eta(e) for e in eta])
    qvel = np.array([frames.qvel_from_nu(v, _R_mj(q)) for v, q in zip(nu, qpos, strict=True)])
    R = frames.rotation_mj_from_quat(qpos[:, 3:7])
    np.testing.assert_allclose(R, np.array([_R_mj(q) for q in qpos]), atol=1e-15)
    np.testing.assert_allclose(frames.euler_from_quat(qpos[:, 3:7]), eta[:, 3:], atol=1e-12)
    np.testing.assert_allclose(
        frames.euler_from_rotations(frames.rotation_ned_from_mj(R)), eta[:, 3:], atol=1e-12
    )
    eta_b, nu_b = frames.states_from_qpos_qvel(qpos, qvel)
    np.testing.assert_allclose(eta_b, eta, atol=1e-12)
    np.testing.assert_allclose(nu_b, nu, atol=1e-13)
    # Over leading axes too (vehicles x steps), and for quaternions that are not unit.
    eta2, _ = frames.states_from_qpos_qvel(
        qpos.reshape(4, 10, 7) * [1, 1, 1, 2, 2, 2, 2], qvel.reshape(4, 10, 6)
    )
    np.testing.assert_allclose(eta2.reshape(40, 6), eta, atol=1e-12)


def _nu_after(model, qpos0, qvel0, qacc, s: float) -> np.ndarray:
    """nu after s seconds of a constant qacc: the velocity changes linearly; the pose moves
    with the mean velocity over the interval (second order in s)."""
    qpos = qpos0.copy()
    mujoco.mj_integratePos(model, qpos, qvel0 + 0.5 * qacc * s, s)
    return frames.nu_from_qvel(qvel0 + qacc * s, _R_mj(qpos))


def test_the_body_acceleration_is_the_derivative_of_the_body_velocity():
    """Move the free joint for +-h with a constant qacc (the velocity changing linearly, the
    pose integrated by MuJoCo's own `mj_integratePos`): the central difference of nu equals
    `nu_dot_from_qacc` at the middle."""
    model = mujoco.MjModel.from_xml_string(
        "<mujoco><worldbody><body><freejoint/><geom size='1'/></body></worldbody></mujoco>"
    )
    rng = np.random.default_rng(3)
    h = 1e-5
    for eta, nu in zip(*_poses(20, seed=4), strict=True):
        qpos0 = frames.qpos_from_eta(eta)
        qvel0 = frames.qvel_from_nu(nu, _R_mj(qpos0))
        qacc = rng.normal(0, 1, 6)

        ahead, behind = (_nu_after(model, qpos0, qvel0, qacc, s) for s in (h, -h))
        numeric = (ahead - behind) / (2 * h)
        np.testing.assert_allclose(
            frames.nu_dot_from_qacc(qacc, nu, _R_mj(qpos0)), numeric, rtol=1e-6, atol=1e-6
        )
