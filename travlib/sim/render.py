"""Pictures of a robot from pybullet's CPU renderer (no screen, no GPU needed)."""

from __future__ import annotations

import numpy as np
import pybullet
from pybullet_utils.bullet_client import BulletClient

from ..robot_spec import DEFAULT_ROBOT
from ._quiet import quiet_c_output
from .robots import get_robot
from .urdf import urdf_path


def render_robot(robot: str = DEFAULT_ROBOT, width_px: int = 640, height_px: int = 480,
                 eye_m=(0.9, -0.9, 0.7), target_m=(0.0, 0.0, 0.12), fov_deg: float = 40.0) -> np.ndarray:
    """An RGB image ``(height_px, width_px, 3)`` of ``robot`` resting on flat ground.

    The robot sits at the origin facing ``+x``; the camera looks from ``eye_m`` at
    ``target_m`` [m]. Uses its own DIRECT client, closed before returning.
    """
    spec = get_robot(robot)
    with quiet_c_output():
        c = BulletClient(connection_mode=pybullet.DIRECT)
    try:
        half = [2.0, 2.0, 0.01]
        ground = c.createVisualShape(pybullet.GEOM_BOX, halfExtents=half, rgbaColor=[0.8, 0.8, 0.75, 1])
        c.createMultiBody(0, c.createCollisionShape(pybullet.GEOM_BOX, halfExtents=half), ground,
                          basePosition=[0, 0, -0.01])
        with urdf_path(spec) as path:
            c.loadURDF(path, basePosition=[0, 0, spec.base_height_m])
        view = c.computeViewMatrix(cameraEyePosition=list(eye_m), cameraTargetPosition=list(target_m),
                                   cameraUpVector=[0, 0, 1])
        proj = c.computeProjectionMatrixFOV(fov=fov_deg, aspect=width_px / height_px, nearVal=0.05, farVal=10)
        _, _, rgba, _, _ = c.getCameraImage(width_px, height_px, view, proj, lightDirection=[1, -1, 2],
                                            shadow=1, renderer=pybullet.ER_TINY_RENDERER)
    finally:
        c.disconnect()
    return np.reshape(np.asarray(rgba, dtype=np.uint8), (height_px, width_px, 4))[..., :3]
