"""Pictures of a vehicle in its basin, through MuJoCo's offscreen renderer (`mujoco.Renderer`).

The camera chases the vehicle: it looks at the vehicle's body along its heading, from one hull
length behind its stern and a little above (`CHASE_HULL_LENGTHS`, `ELEVATION_DEG`), the hull
length being the vehicle's own size (twice its geoms' farthest reach from its origin: 2.67 m
for the DUSAUV, hull and shrouds; 1.09 m for the BlueROV2 Heavy, its frame's corners), so
that every vehicle fills the picture alike (6% of the DUSAUV's pixels, 9% of the Heavy's).

The renderer needs an OpenGL context. MuJoCo picks its backend from the environment variable
`MUJOCO_GL` when it is first imported: `egl` (a GPU's or Mesa's EGL, headless), `osmesa`
(software, headless) or `glfw` (a window system, the default). Where none can be made, making
a `VehicleCamera` is an `InputError` naming `render_mode` that says so, in one line; every
later one in the process is refused with the same line without asking MuJoCo again (a second
failed glfw context aborts the interpreter). A MUJOCO_GL that MuJoCo does not know is set
aside when `sim` is imported (sim/opengl.py), and drawing is then refused naming MUJOCO_GL.
"""

from __future__ import annotations

import os

import mujoco
import numpy as np

from sim import opengl
from sim.errors import InputError, one_line
from sim.world.fossen_batch import FossenBatchPlant
from sim.world.plant import PhysicsPlant, Plant, PluginPlant
from sim.world.vehicle_model import vehicle_body

# The picture's size (pixels): MuJoCo's default offscreen buffer.
WIDTH, HEIGHT = 640, 480
# Decision: the camera stands one hull length behind the stern (1.5 hull lengths from the
# body's centre), near enough that the hull covers a fair part of the picture (6-9% of its
# pixels), far enough to show where it heads and what is near it.
CHASE_HULL_LENGTHS = 1.0
# Decision: 20 deg above the body's horizontal plane, so that the hull is seen from above its
# stern and the floor beneath it shows its depth.
ELEVATION_DEG = -20.0


class VehicleCamera:
    """A camera that follows one vehicle of a plant: `frame(i)` is an (HEIGHT, WIDTH, 3)
    uint8 picture of vehicle i at its state now."""

    def __init__(self, plant: Plant, *, width: int = WIDTH, height: int = HEIGHT) -> None:
        self.plant = plant
        # One model for a batch on the plugin paths, one per vehicle on the Python paths
        # (the paper's law and the fossen family's): the first draws any of them.
        if isinstance(plant, PluginPlant | FossenBatchPlant):
            self.model = plant.model
        elif isinstance(plant, PhysicsPlant):
            self.model = plant.physics[0].model
        else:
            raise TypeError(f"no model to draw in {type(plant).__name__}")
        model = self.model
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, width)
        model.vis.global_.offheight = max(model.vis.global_.offheight, height)
        invalid = opengl.problem()
        if invalid is not None:
            raise InputError(None, opengl.ENV, f"'rgb_array' cannot draw: {invalid}")
        failed = opengl.failure()
        if failed is not None:  # asking MuJoCo again could abort the interpreter
            raise InputError(None, "render_mode", failed)
        try:
            self.renderer = mujoco.Renderer(model, height, width)
        except Exception as exc:  # every backend fails in its own way
            backend = os.environ.get(opengl.ENV) or "unset"
            message = (
                f"'rgb_array' needs an OpenGL context and none could be made (MUJOCO_GL = "
                f"{backend}: {one_line(exc)}); set MUJOCO_GL=egl or MUJOCO_GL=osmesa before "
                "Python starts, or leave render_mode unset and write the episode as a Rerun "
                "recording (record_episode)"
            )
            opengl.remember_failure(message)
            raise InputError(None, "render_mode", message) from None
        self.data = mujoco.MjData(model)
        body = model.body(vehicle_body(model))
        joint = int(body.jntadr[0])
        self._qpos = int(model.jnt_qposadr[joint])
        self._qvel = int(model.jnt_dofadr[joint])
        self._body = body.id
        self.hull_length_m = hull_length(model, body.id)
        # A free camera placed at every frame: its look-at point the body, its distance from
        # it the chase distance (MuJoCo's tracking camera keeps its own distance and lags).
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        self.camera.distance = (0.5 + CHASE_HULL_LENGTHS) * self.hull_length_m
        self.camera.elevation = ELEVATION_DEG

    def frame(self, i: int = 0) -> np.ndarray:
        """Vehicle i now, seen from behind: (height, width, 3) uint8."""
        qpos, qvel = self.plant.joint_state()
        d = self.data
        d.qpos[self._qpos : self._qpos + 7] = qpos[i]
        d.qvel[self._qvel : self._qvel + 6] = qvel[i]
        mujoco.mj_kinematics(self.model, d)
        mujoco.mj_camlight(self.model, d)
        # Behind the hull: the camera looks along its heading.
        w, x, y, z = qpos[i, 3:7]
        self.camera.azimuth = float(
            np.degrees(np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)))
        )
        self.camera.lookat[:] = d.xpos[self._body]
        self.renderer.update_scene(d, camera=self.camera)
        return self.renderer.render()

    def close(self) -> None:
        self.renderer.close()


def hull_length(model: mujoco.MjModel, body: int) -> float:
    """The vehicle's length (m): twice the farthest reach of its body's geoms from the body's
    origin (each geom's offset plus its bounding radius)."""
    geoms = np.flatnonzero(model.geom_bodyid == body)
    if geoms.size == 0:
        raise InputError(None, "render_mode", "the vehicle's body has no geom to draw")
    reach = np.linalg.norm(model.geom_pos[geoms], axis=1) + model.geom_rbound[geoms]
    return float(2.0 * reach.max())
