"""The names of the vehicle's state, eq. (2)-(3): eta = [x, y, z, phi, theta, psi] (the NED
position, m, and the zyx Euler angles, rad) and nu = [u, v, w, p, q, r] (the body-frame linear
and angular velocities, m/s and rad/s), in the order of the state vector [eta; nu]
(sim/dynamics/reference.py). The one table of them: trajectory.csv's state columns
(`sim.run.result.STATE_COLUMNS`), the measurement's signals (`controllers.protocol.MEASURED`)
and the figures' columns (`sim.outputs.plots.REQUIRED_COLUMNS`) are made from it. It sits
here, below both `controllers` and `sim.world`, so that every layer may import it.
"""

from __future__ import annotations

POSITION = ("x", "y", "z")
ATTITUDE = ("phi", "theta", "psi")
LINEAR_VELOCITY = ("u", "v", "w")
ANGULAR_VELOCITY = ("p", "q", "r")
STATE_NAMES = (*POSITION, *ATTITUDE, *LINEAR_VELOCITY, *ANGULAR_VELOCITY)
