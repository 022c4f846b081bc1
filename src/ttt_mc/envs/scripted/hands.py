"""The hand models of the scripted grasps: where the grasp point goes, how the hand is turned, open/close commands.

:class:`ParallelGripper` (Franka: fingertip midpoint, top-down, close = all fingers -1) or :class:`AllegroGrasp`
(Kuka: a pinch point in front of the palm, fingers against thumb, or hooked round a low object, see its
docstring). Objects are grasped at :func:`~ttt_mc.envs.assets.objects.grasp_part` of their geometry, not at their
bounding-box centre.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from ttt_mc.envs import constants as C
from ttt_mc.envs.assets import cabinet, kuka
from ttt_mc.envs.assets.objects import GraspPart
from ttt_mc.envs.robot import RobotDescription
from ttt_mc.envs.scripted.ik import NUM_ARM_JOINTS, closest_frame, unit_vector

# Franka's usual "ready" pose (elbow up, hand pointing down along the base's +x): the posture the grasping
# policies prefer, so the elbow stays clear of the table. PixMC's default pose points the hand sideways.
FRANKA_READY_POSTURE = (0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785)
PRE_PULL_DISTANCE = 0.1  # pre-grasp point in front of the drawer handle
KUKA_PRE_PULL_DISTANCE = 0.05  # nearer for the Kuka: 0.1 m before a low, near handle folds its elbow to the limit
GRIP_OPEN, GRIP_CLOSE = 1.0, -1.0
DOWN, UP, TOWARDS_CABINET = (0.0, 0.0, -1.0), (0.0, 0.0, 1.0), (-1.0, 0.0, 0.0)  # world directions
FRANKA_GRASP_DEPTH = 0.0225  # the fingertip midpoint goes at most this far below the top of a tall object
KUKA_GRASP_DEPTH = 0.035  # the Allegro pinch point likewise (the palm stays above the object)
# Half extent of the drawer handle bar (14 x 21 mm) along the Kuka's 45 deg pinch axis.
KUKA_HANDLE_HALF_DIAGONAL = (cabinet.HANDLE_BAR_DEPTH + cabinet.HANDLE_Z[1] - cabinet.HANDLE_Z[0]) / (2 * math.sqrt(2))


def held_near_top(part: GraspPart, depth: float) -> np.ndarray:
    """Grasp offset from the object's origin: the part's centre, but never more than ``depth`` below its top (a
    tall box is held near its top, the palm above it)."""
    offset = part.centre.copy()
    offset[2] = max(part.centre[2], part.top - depth)
    return offset


@dataclass(frozen=True)
class ParallelGripper:
    """Franka: the fingertip midpoint is the grasp point; top-down, fingers across one of the part's axes;
    drawers are gripped from the front with the fingers closing vertically, the hand kept level."""

    sites: tuple[str, ...] | None = None  # None: the robot's fingertip sites
    depth: float = FRANKA_GRASP_DEPTH
    posture: tuple[float, ...] = FRANKA_READY_POSTURE
    pre_pull: float = PRE_PULL_DISTANCE
    keep_orientation_while_pulling: bool = True

    def grasp_offset(self, part: GraspPart) -> np.ndarray:
        return held_near_top(part, self.depth)

    def orientation(self, current: np.ndarray, closing_axes: Sequence[Sequence[float]]) -> np.ndarray:
        return closest_frame(current, DOWN, closing_axes)

    def handle_orientation(self, current: np.ndarray) -> np.ndarray:
        return closest_frame(current, TOWARDS_CABINET, [UP])

    def command(self, closed: bool) -> float:
        return GRIP_CLOSE if closed else GRIP_OPEN


def allegro_frame(heading: Sequence[float], tilt: float = C.KUKA_GRASP_TILT) -> np.ndarray:
    """Mount rotation for an Allegro pinch: the palm faces down, tilted by ``tilt`` rad, and the fingers (mount
    z) point along the horizontal unit ``heading`` (:meth:`AllegroGrasp.finger_axis`)."""
    a = np.asarray(heading, float)
    up = np.array([0.0, 0.0, 1.0])
    return mount_frame(palm=-math.sin(tilt) * a - math.cos(tilt) * up, fingers=math.cos(tilt) * a - math.sin(tilt) * up)


def mount_frame(palm: Sequence[float], fingers: Sequence[float]) -> np.ndarray:
    """Allegro mount rotation whose local x is the palm normal and local z the finger direction."""
    x, z = unit_vector(palm), unit_vector(fingers)
    return np.stack([x, np.cross(z, x), z], axis=1)


class AllegroGrasp:
    """Kuka: a pinch between the thumb and the index/middle/ring fingers, at the mount's ``palm_grasp`` site.

    With the palm facing down (tilted, so the iiwa reaches the near table; a level palm would need the elbow
    beyond its 120 deg limit), the object sits in front of the palm between the fingers (on its far side) and
    the opposed thumb (on its near side). The fingers are driven to a *wall* just short of the object's far face
    (``C.KUKA_FINGER_WALL_GAP``) and the thumb past the near face: the thumb alone squeezes (0.7 Nm) against
    fingers that hold their position. Closing all four digits at full effort instead pushes the thumb back:
    three 0.7 Nm fingers beat one 0.7 Nm thumb and the object is shoved out of the hand.

    A part of half height under ``C.KUKA_HOOK_HALF_HEIGHT`` (the banana) is *hooked* instead: walled fingertips
    would reach the table before the part, and the thumb's arc passes some 4 cm from the pinch site, over a low part
    at the site. The fingers are curled back (``C.KUKA_HOOK_FINGER``) before the descent, so their tips come down
    behind the part's far side; the pinch site goes to the part's bottom, ``C.KUKA_HOOK_SETBACK`` beyond the part
    along the fingers, where the closing thumb meets the part's near side low and pushes it into the fingertips.

    On a drawer handle the palm faces the cabinet and the floor at 45 deg, fingers up and forward, so the
    fingertips close behind the bar's top and the thumb under its front: pulling presses the bar into the
    fingertips rather than sliding it out of a pinch. The wrist is left free while pulling (a fixed hand
    orientation folds the elbow to its limit before the drawer is open).
    """

    sites = (kuka.GRASP_SITE,)
    depth = KUKA_GRASP_DEPTH
    posture = None  # PixMC's default arm pose
    pre_pull = KUKA_PRE_PULL_DISTANCE
    keep_orientation_while_pulling = False

    def __init__(self, model: mujoco.MjModel, robot: RobotDescription, half_width: float, hook: bool = False) -> None:
        self.hook = hook
        if hook:
            finger, open_finger, open_thumb = C.KUKA_HOOK_FINGER, C.KUKA_HOOK_FINGER, C.KUKA_HOOK_OPEN_THUMB
        else:
            flex = finger_wall_flex(model, robot, half_width + C.KUKA_FINGER_WALL_GAP)
            finger = (0.0, flex, C.KUKA_DISTAL_RATIO * flex, C.KUKA_DISTAL_RATIO * flex)
            open_finger, open_thumb = C.KUKA_OPEN_FINGER, C.KUKA_OPEN_THUMB
        self.open = np.array([*open_finger * 3, *open_thumb])
        self.closed = np.array([*finger * 3, *C.KUKA_SQUEEZE_THUMB])

    @staticmethod
    def finger_axis(closing_axes: Sequence[Sequence[float]]) -> np.ndarray:
        """The part's closing axis nearest world x, pointing away from the robot (its base faces world -x): the
        fingers' horizontal heading."""
        axis = unit_vector(max(closing_axes, key=lambda a: abs(a[0])))
        return -axis if axis[0] > 0 else axis

    def grasp_offset(self, part: GraspPart) -> np.ndarray:
        if not self.hook:
            return held_near_top(part, self.depth)
        offset = part.centre + C.KUKA_HOOK_SETBACK * self.finger_axis(part.closing_axes)
        offset[2] = 2 * part.centre[2] - part.top  # the part's bottom (its geom is symmetric about its centre)
        return offset

    def orientation(self, current: np.ndarray, closing_axes: Sequence[Sequence[float]]) -> np.ndarray:
        return allegro_frame(self.finger_axis(closing_axes))

    def handle_orientation(self, current: np.ndarray) -> np.ndarray:
        return mount_frame(palm=(-1.0, 0.0, -1.0), fingers=(-1.0, 0.0, 1.0))

    def command(self, closed: bool) -> np.ndarray:
        return self.closed if closed else self.open


def finger_wall_flex(model: mujoco.MjModel, robot: RobotDescription, reach: float) -> float:
    """Flexion ``s`` (joint 1 = s, joints 2, 3 = ``KUKA_DISTAL_RATIO`` s) that puts the mean index/middle/ring
    fingertip ``reach`` metres beyond the ``palm_grasp`` site along the finger direction (mount z)."""
    data = mujoco.MjData(model)
    q = np.clip(np.asarray(robot.default_qpos, float), robot.lower, robot.upper)
    mount, site = model.body("allegro_mount").id, model.site(kuka.GRASP_SITE).id
    tips = [model.site(t).id for t in robot.fingertip_sites[:3]]
    adr = [int(model.joint(j).qposadr[0]) for j in robot.joint_names]
    flexes = np.linspace(0.0, robot.upper[NUM_ARM_JOINTS + 1], 400)
    errors = []
    for s in flexes:
        q[NUM_ARM_JOINTS : NUM_ARM_JOINTS + 12] = np.tile([0.0, s, C.KUKA_DISTAL_RATIO * s, C.KUKA_DISTAL_RATIO * s], 3)
        data.qpos[adr] = q
        mujoco.mj_kinematics(model, data)
        axis = data.xmat[mount].reshape(3, 3)[:, 2]
        beyond = (data.site_xpos[tips].mean(axis=0) - data.site_xpos[site]) @ axis
        errors.append(abs(beyond - reach))
    return float(flexes[int(np.argmin(errors))])


Hand = ParallelGripper | AllegroGrasp  # what the grasping policies take: a hand model of either robot
