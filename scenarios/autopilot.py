"""A depth-and-heading autopilot of your own, in the controller protocol (docs/controllers.md)."""

import numpy as np


def make(spec):
    k = spec.params  # the scenario's [controller.params]: the gains
    rps_per_mps = 2.6  # DUSAUV's steady speed: u = u0 n / n0 with u0 = 2 m/s at n0 = 5.2 rev/s

    def autopilot(m, cmd):
        # Heading: the port thrusters (1, 3) faster than the starboard ones turn to starboard.
        e_psi = np.angle(np.exp(1j * (cmd.psi_cmd - m.psi)))  # wrapped to (-pi, pi]
        yaw = k["k_psi"] * e_psi - k["k_r"] * m.r
        # Depth through pitch: nose down (theta < 0) to go deeper; the upper thrusters (1, 2)
        # faster than the lower ones pitch the nose down.
        theta_cmd = np.clip(-k["k_z"] * (cmd.z_cmd - m.z), -0.35, 0.35)
        pitch = k["k_theta"] * (m.theta - theta_cmd) + k["k_q"] * m.q
        n = rps_per_mps * cmd.u_cmd
        out = np.column_stack([n + yaw + pitch, n - yaw + pitch, n + yaw - pitch, n - yaw - pitch])
        return np.clip(out, spec.n_min_rps[:, None], spec.n_max_rps[:, None])

    return autopilot
