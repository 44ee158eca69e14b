"""Kinematics of eq. (2)-(3) in the paper's frames: NED earth, FRD body, zyx Euler angles.

Pure numpy, no MuJoCo: the force law, the reference integrator and the controllers use these,
and the loop's parts and the recording their forms over arrays of N attitudes (`rotations_ned`,
`euler_rates`); `sim.world.frames` maps the same quantities to MuJoCo's frames.
"""

from __future__ import annotations

import math

import numpy as np


def rotation_ned(phi: float, theta: float, psi: float) -> np.ndarray:
    """J1(eta2) of eq. (2): body-to-NED rotation for zyx Euler angles (rad)."""
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    return np.array(
        [
            [cp * ct, -sp * cf + cp * st * sf, sp * sf + cp * cf * st],
            [sp * ct, cp * cf + sp * st * sf, -cp * sf + sp * st * cf],
            [-st, ct * sf, ct * cf],
        ]
    )


def euler_rate_matrix(phi: float, theta: float) -> np.ndarray:
    """J2(eta2) of eq. (3): [phi, theta, psi]_dot = J2 [p, q, r] (singular at theta = +-90 deg)."""
    cf, sf = math.cos(phi), math.sin(phi)
    ct, tt = math.cos(theta), math.tan(theta)
    return np.array([[1.0, sf * tt, cf * tt], [0.0, cf, -sf], [0.0, sf / ct, cf / ct]])


def rotations_ned(phi: np.ndarray, theta: np.ndarray, psi: np.ndarray) -> np.ndarray:
    """J1 of eq. (2) for arrays of zyx Euler angles: (n, 3, 3) body-to-NED rotations, as
    `rotation_ned` row by row."""
    cf, sf = np.cos(phi), np.sin(phi)
    ct, st = np.cos(theta), np.sin(theta)
    cp, sp = np.cos(psi), np.sin(psi)
    return np.stack(
        [
            np.stack([cp * ct, -sp * cf + cp * st * sf, sp * sf + cp * cf * st], axis=-1),
            np.stack([sp * ct, cp * cf + sp * st * sf, -cp * sf + sp * st * cf], axis=-1),
            np.stack([-st, ct * sf, ct * cf], axis=-1),
        ],
        axis=-2,
    )


def euler_rates(att: np.ndarray, rates: np.ndarray) -> np.ndarray:
    """(N, 3) [phi, theta, psi]_dot = J2 [p, q, r] of eq. (3) for attitudes (N, 3) [phi,
    theta, psi] and body rates (N, 3) [p, q, r] (singular at theta = +-90 deg)."""
    phi, theta = att[:, 0], att[:, 1]
    p, q, r = rates[:, 0], rates[:, 1], rates[:, 2]
    sf, cf, ct = np.sin(phi), np.cos(phi), np.cos(theta)
    return np.stack(
        [p + (q * sf + r * cf) * np.tan(theta), q * cf - r * sf, (q * sf + r * cf) / ct], 1
    )


def euler_from_rotation(R: np.ndarray) -> np.ndarray:
    """[phi, theta, psi] (rad) of a body-to-NED rotation; psi in (-pi, pi]."""
    theta = -math.asin(max(-1.0, min(1.0, float(R[2, 0]))))
    phi = math.atan2(float(R[2, 1]), float(R[2, 2]))
    psi = math.atan2(float(R[1, 0]), float(R[0, 0]))
    return np.array([phi, theta, psi])


def wrap_angle(a: np.ndarray | float) -> np.ndarray | float:
    """Angle(s) wrapped to (-pi, pi]."""
    return -((-np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi)
