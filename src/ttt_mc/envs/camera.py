"""Where world points fall in a camera's square image, for every env of a batch at once.

Used to say whether the goal is in the wrist camera's view (``oracle_goal="in_view"`` of the reach tasks, the
representation probe's targets). MuJoCo cameras look along their local -z with +y up; the port renders square
pixels, so ``fovy`` is the field of view both ways (docs/pixmc_spec.md §1.6).
"""

from __future__ import annotations

import math

import numpy as np

from ttt_mc.envs.sim import BatchSim


def project_to_image(sim: BatchSim, camera: str, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One world point per env (N, 3) projected into ``camera``'s image at the sim's current state.

    Returns ``uv`` (N, 2) in image widths (u to the right, v down, (0.5, 0.5) the centre) and ``in_view`` (N,)
    bool: in front of the camera and inside the image.
    """
    pos, axes = sim.camera_pose(camera)
    x, y, z = np.einsum("nij,ni->jn", axes, points - pos)  # the points in camera coordinates
    focal = 0.5 / math.tan(math.radians(sim.model.cam_fovy[sim.model.camera(camera).id]) / 2)  # image widths
    depth = np.maximum(-z, 1e-9)
    uv = np.stack([0.5 + focal * x / depth, 0.5 - focal * y / depth], axis=1)
    inside = np.all((uv >= 0.0) & (uv < 1.0), axis=1)
    return uv, (z < 0) & inside
