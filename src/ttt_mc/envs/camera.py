"""Where world points fall in a camera's square image, for every env of a batch at once.

Used to say whether the goal is in the wrist camera's view (``oracle_goal="in_view"`` of the reach tasks, the
representation probe's targets). MuJoCo cameras look along their local -z with +y up; the port renders square
pixels, so ``fovy`` is the field of view both ways (docs/pixmc_spec.md §1.6).
"""

from __future__ import annotations

import math

import numpy as np

from ttt_mc.envs.sim import BatchSim


def _camera_coordinates(sim: BatchSim, camera: str, points: np.ndarray) -> tuple[np.ndarray, float]:
    """``points`` (N, 3) in ``camera``'s coordinates (3, N) and its focal length in image widths."""
    pos, axes = sim.camera_pose(camera)
    focal = 0.5 / math.tan(math.radians(sim.model.cam_fovy[sim.model.camera(camera).id]) / 2)
    return np.einsum("nij,ni->jn", axes, points - pos), focal


def project_to_image(sim: BatchSim, camera: str, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One world point per env (N, 3) projected into ``camera``'s image at the sim's current state.

    Returns ``uv`` (N, 2) in image widths (u to the right, v down, (0.5, 0.5) the centre) and ``in_view`` (N,)
    bool: in front of the camera and inside the image.
    """
    (x, y, z), focal = _camera_coordinates(sim, camera, points)
    depth = np.maximum(-z, 1e-9)
    uv = np.stack([0.5 + focal * x / depth, 0.5 - focal * y / depth], axis=1)
    inside = np.all((uv >= 0.0) & (uv < 1.0), axis=1)
    return uv, (z < 0) & inside


def projected_diameter(sim: BatchSim, camera: str, centres: np.ndarray, radius: float) -> np.ndarray:
    """The image diameter (N,), in image widths, of a sphere of ``radius`` at each env's centre (N, 3).

    Its angular diameter through the focal length, ``2 f tan(asin(r / distance))``: exact on the optical axis;
    off it the image is an ellipse whose long side is longer by about ``1 / cos`` of the angle to the axis. Inf
    where the camera is inside the sphere.
    """
    coordinates, focal = _camera_coordinates(sim, camera, centres)
    distance = np.linalg.norm(coordinates, axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        half_angle_tan = radius / np.sqrt(np.maximum(distance**2 - radius**2, 0.0))
    return 2 * focal * half_angle_tan
