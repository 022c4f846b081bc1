"""Scripted controllers that solve the PixMC tasks from the oracle state, to show each task is solvable.

The core is :class:`DifferentialIK`: damped least squares on the arm joints that moves a grasp point (the mean
of some robot sites, by default the fingertip grasp points) to a position and, optionally, the hand to an
orientation. It uses ``mujoco.mj_jacSite``/``mj_jacBody`` on a private ``MjData`` into which the robot's joint
positions are written (kinematics only), so it needs nothing but the env's model and the joint positions,
which the oracle state carries (scaled) in its proprio prefix.

A joint change ``dq`` becomes PixMC's delta-target action by aiming the drive target at ``q + LEAD * dq``: the
PD drive (kp 400, kd 80) lags by about kd/kp = 0.2 s, so a target only ``dq`` ahead would make the arm crawl.
The env integrates the target from its previous value, so :class:`TargetMirror` replays that integration.

Everything robot-specific comes from a :class:`~ttt_mc.envs.robot.RobotDescription`, the body carrying the
wrist camera (the "hand") and, for grasping, a hand model: :class:`ParallelGripper` (Franka: fingertip
midpoint, top-down, close = all fingers -1) or :class:`AllegroGrasp` (Kuka: a pinch point in front of the palm,
fingers against thumb, or hooked round a low object, see its docstring). Objects are grasped at
:func:`~ttt_mc.envs.assets.objects.grasp_part` of their geometry, not at their bounding-box centre.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import mujoco
import numpy as np
import torch
from tensordict import TensorDictBase
from torchrl.envs.utils import step_mdp

from ttt_mc.envs import constants as C
from ttt_mc.envs.assets import cabinet, kuka
from ttt_mc.envs.assets.objects import GraspPart, grasp_part
from ttt_mc.envs.robot import RobotDescription
from ttt_mc.envs.tasks.pick import GOAL_HEIGHT as PICK_GOAL_HEIGHT
from ttt_mc.envs.tasks.pick import OBJECT

if TYPE_CHECKING:
    from ttt_mc.envs.pixmc_env import PixMCEnv

NUM_ARM_JOINTS = 7  # Franka and iiwa7 both list their 7 arm joints first
IK_DAMPING = 0.05  # DLS damping: bounds the step near singularities
ROT_WEIGHT = 0.3  # metres per radian when orientation and position errors are solved together
NULLSPACE_GAIN = 0.05  # pull towards a preferred posture in the Jacobian's null space
# Franka's usual "ready" pose (elbow up, hand pointing down along the base's +x): the posture the grasping
# policies prefer, so the elbow stays clear of the table. PixMC's default pose points the hand sideways.
FRANKA_READY_POSTURE = (0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785)
MAX_CART_STEP = 0.02  # metres: the position error used per step is clipped to this (a speed limit)
CARRY_MAX_STEP = 0.008  # slower while holding something, so it does not slip out of the fingers
LEAD = 4.0  # drive target = q + LEAD * dq, compensating the PD drive's lag (see module docstring)

APPROACH_HEIGHT = 0.1  # pre-grasp point above the object's centre
APPROACH_CLEARANCE = 0.04  # ...but at least this far above the grasp point (a tall box, held near its top)
PRE_PULL_DISTANCE = 0.1  # pre-grasp point in front of the drawer handle
KUKA_PRE_PULL_DISTANCE = 0.05  # nearer for the Kuka: 0.1 m before a low, near handle folds its elbow to the limit
AT_TARGET = 0.012  # metres: close enough to move to the next phase
ALIGNED = 0.15  # radians: hand orientation close enough to descend
CLOSE_STEPS = 15  # control steps with the gripper closing before lifting (0.04 m at 0.0125 m/step + squeeze)
LOST_GRASP = 0.06  # metres between grasp point and object that means the object was dropped
GRIP_OPEN, GRIP_CLOSE = 1.0, -1.0
DOWN, UP, TOWARDS_CABINET = (0.0, 0.0, -1.0), (0.0, 0.0, 1.0), (-1.0, 0.0, 0.0)  # world directions
PULL_LEAD = 0.02  # metres: how far ahead of the drawer handle the grasp point is aimed while pulling
FRANKA_GRASP_DEPTH = 0.0225  # the fingertip midpoint goes at most this far below the top of a tall object
KUKA_GRASP_DEPTH = 0.035  # the Allegro pinch point likewise (the palm stays above the object)
# Half extent of the drawer handle bar (14 x 21 mm) along the Kuka's 45 deg pinch axis.
KUKA_HANDLE_HALF_DIAGONAL = (cabinet.HANDLE_BAR_DEPTH + cabinet.HANDLE_Z[1] - cabinet.HANDLE_Z[0]) / (2 * math.sqrt(2))


def _unit(v: Sequence[float]) -> np.ndarray:
    v = np.asarray(v, float)
    return v / np.linalg.norm(v)


def frame(approach: Sequence[float], closing: Sequence[float]) -> np.ndarray:
    """Hand rotation matrix whose local z is ``approach`` and local y is ``closing`` (the finger axis)."""
    z, y = _unit(approach), _unit(closing)
    return np.stack([np.cross(y, z), y, z], axis=1)


def rotation_error(current: np.ndarray, desired: np.ndarray) -> np.ndarray:
    """World-frame rotation vector taking ``current`` to ``desired`` (both 3x3)."""
    q_cur, q_des, err = np.zeros(4), np.zeros(4), np.zeros(3)
    mujoco.mju_mat2Quat(q_cur, current.ravel())
    mujoco.mju_mat2Quat(q_des, desired.ravel())
    mujoco.mju_subQuat(err, q_des, q_cur)  # q_des = q_cur * exp(err): err is in the current frame
    return current @ err


def closest_frame(current: np.ndarray, approach: Sequence[float], closings: Sequence[Sequence[float]]) -> np.ndarray:
    """Of the frames ``frame(approach, +-c)`` per candidate finger axis ``c``, the one nearest ``current``.

    A parallel gripper is symmetric under a half turn about its approach axis (a cube under quarter turns),
    so several hand orientations grasp equally well; the nearest one avoids needless wrist spins.
    """
    options = [frame(approach, sign * np.asarray(c, float)) for c in closings for sign in (1.0, -1.0)]
    return min(options, key=lambda r: np.linalg.norm(rotation_error(current, r)))


def unscale_q(q_scaled: np.ndarray, robot: RobotDescription) -> np.ndarray:
    """Invert the proprio scaling ``2 (q - lower) / (upper - lower) - 1`` (docs/pixmc_spec.md §1.6)."""
    lower, upper = np.asarray(robot.lower), np.asarray(robot.upper)
    return lower + (np.asarray(q_scaled, float) + 1.0) * (upper - lower) / 2.0


class DifferentialIK:
    """Damped-least-squares IK for a grasp point and a hand orientation on the arm joints of a robot."""

    def __init__(
        self,
        model: mujoco.MjModel,
        robot: RobotDescription,
        sites: Sequence[str] | None = None,
        posture: Sequence[float] | None = None,
    ) -> None:
        self.model = model
        self.robot = robot
        self.site_ids = [model.site(s).id for s in (sites or robot.fingertip_sites)]
        self.hand_id = int(model.cam_bodyid[model.camera(robot.camera).id])
        joints = [model.joint(j) for j in robot.joint_names]
        self.qpos_adr = np.array([int(j.qposadr[0]) for j in joints])
        self.arm_dofs = np.array([int(j.dofadr[0]) for j in joints[:NUM_ARM_JOINTS]])
        self.posture = np.asarray(posture if posture is not None else robot.default_qpos[:NUM_ARM_JOINTS])
        self._data = mujoco.MjData(model)
        self._jp, self._jr = np.zeros((3, model.nv)), np.zeros((3, model.nv))

    def load(self, q: np.ndarray) -> None:
        """Pose the private copy at robot joint positions ``q`` (DOF order) and compute the kinematics."""
        self._data.qpos[self.qpos_adr] = q
        mujoco.mj_kinematics(self.model, self._data)
        mujoco.mj_comPos(self.model, self._data)

    def grasp_point(self) -> np.ndarray:
        """Mean of the IK sites at the loaded pose."""
        return self._data.site_xpos[self.site_ids].mean(axis=0)

    def hand_rotation(self) -> np.ndarray:
        return self._data.xmat[self.hand_id].reshape(3, 3).copy()

    def _jacobian(self, with_rotation: bool) -> np.ndarray:
        jp = np.zeros((3, self.arm_dofs.size))
        for sid in self.site_ids:
            mujoco.mj_jacSite(self.model, self._data, self._jp, None, sid)
            jp += self._jp[:, self.arm_dofs] / len(self.site_ids)
        if not with_rotation:
            return jp
        mujoco.mj_jacBody(self.model, self._data, None, self._jr, self.hand_id)
        return np.vstack([jp, ROT_WEIGHT * self._jr[:, self.arm_dofs]])

    def delta_q(
        self,
        q: np.ndarray,
        pos: np.ndarray,
        rot: np.ndarray | None = None,
        max_step: float = MAX_CART_STEP,
    ) -> np.ndarray:
        """Arm joint change moving the grasp point towards ``pos`` (and the hand towards ``rot``) from ``q``.

        The position error is clipped to ``max_step`` metres, which bounds the hand's speed.
        """
        self.load(q)
        err = np.asarray(pos, float) - self.grasp_point()
        norm = np.linalg.norm(err)
        if norm > max_step:
            err *= max_step / norm
        jac = self._jacobian(rot is not None)
        if rot is not None:
            err = np.concatenate([err, ROT_WEIGHT * rotation_error(self.hand_rotation(), rot)])
        pinv = jac.T @ np.linalg.inv(jac @ jac.T + IK_DAMPING**2 * np.eye(jac.shape[0]))
        # Exact null-space projector (undamped pseudo-inverse): the posture pull must not leak into the task.
        null_space = np.eye(self.arm_dofs.size) - np.linalg.pinv(jac, rcond=1e-3) @ jac
        null = null_space @ (NULLSPACE_GAIN * (self.posture - q[:NUM_ARM_JOINTS]))
        return pinv @ err + null


class TargetMirror:
    """The env's drive target, replayed from the actions (``target += speed * dt * scale * a``, clamped)."""

    def __init__(self, robot: RobotDescription, q0: np.ndarray) -> None:
        self.lower, self.upper = np.asarray(robot.lower), np.asarray(robot.upper)
        self.per_unit = np.asarray(robot.speed_scale) * C.CONTROL_DT * C.ACTION_SCALE
        self.target = np.clip(np.asarray(q0, float), self.lower, self.upper)

    def action_towards(self, desired: np.ndarray, dofs: slice) -> np.ndarray:
        """Action (zeros outside ``dofs``) moving the target towards ``desired`` on ``dofs``."""
        act = np.zeros_like(self.target)
        act[dofs] = (desired - self.target[dofs]) / self.per_unit[dofs]
        return np.clip(act, -C.ACTION_CLIP, C.ACTION_CLIP)

    def apply(self, action: np.ndarray) -> None:
        clipped = np.clip(action, -C.ACTION_CLIP, C.ACTION_CLIP)
        self.target = np.clip(self.target + self.per_unit * clipped, self.lower, self.upper)


class _ArmPolicy:
    """Shared plumbing: joint positions from the oracle state, IK towards a pose, a hand command."""

    def __init__(
        self,
        model: mujoco.MjModel,
        robot: RobotDescription,
        sites: Sequence[str] | None = None,
        posture: Sequence[float] | None = None,
    ) -> None:
        self.robot = robot
        self.ik = DifferentialIK(model, robot, sites, posture)
        self.mirror: TargetMirror | None = None

    def reset(self) -> None:
        self.mirror = None

    def _act(
        self,
        state: np.ndarray,
        pos: np.ndarray,
        rot: np.ndarray | None,
        hand: float | np.ndarray,
        max_step: float = MAX_CART_STEP,
    ) -> np.ndarray:
        """Arm towards ``pos``/``rot``; ``hand`` is a constant action for every hand joint (float) or the
        hand joints' desired drive targets (array)."""
        q = unscale_q(state[: self.robot.num_dofs], self.robot)
        if self.mirror is None:  # first step of an episode: the env set its target to the reset q
            self.mirror = TargetMirror(self.robot, q)
        arm, fingers = slice(0, NUM_ARM_JOINTS), slice(NUM_ARM_JOINTS, None)
        act = self.mirror.action_towards(q[arm] + LEAD * self.ik.delta_q(q, pos, rot, max_step), arm)
        act[fingers] = hand if np.isscalar(hand) else self.mirror.action_towards(hand, fingers)[fingers]
        self.mirror.apply(act)
        return act


class ReachPolicy(_ArmPolicy):
    """Move the grasp point onto the goal; orientation is left free. Works for any arm."""

    def __init__(
        self,
        model: mujoco.MjModel,
        robot: RobotDescription,
        goal_slice: slice,
        sites: Sequence[str] | None = None,
    ) -> None:
        super().__init__(model, robot, sites)
        self.goal_slice = goal_slice

    def __call__(self, state: np.ndarray) -> np.ndarray:
        return self._act(state, state[self.goal_slice], None, 0.0)


class Phase(enum.Enum):
    APPROACH = "approach"
    DESCEND = "descend"
    CLOSE = "close"
    CARRY = "carry"


class _GraspPolicy(_ArmPolicy):
    """Approach a pre-grasp point, move in, close the hand, then carry: the shared state machine.

    ``hand`` (:class:`ParallelGripper` or :class:`AllegroGrasp`) gives the IK sites, the preferred posture and
    the open/closed command; subclasses give the hand orientation (:meth:`_orientation`, chosen at the first
    step of an episode).
    """

    at_target = AT_TARGET  # grasp-point tolerance before closing
    keep_orientation_while_carrying = True
    held_reach = 0.0  # metres from the tracked point of the carried thing to where it is grasped

    def __init__(self, model: mujoco.MjModel, robot: RobotDescription, hand: ParallelGripper | AllegroGrasp) -> None:
        super().__init__(model, robot, sites=hand.sites, posture=hand.posture)
        self.hand = hand

    def reset(self) -> None:
        super().reset()
        self.phase, self.rot, self.closing_steps = Phase.APPROACH, None, 0

    def _orientation(self, current: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def _step_phase(self, here: np.ndarray, grasp: np.ndarray, pre: np.ndarray, held: np.ndarray) -> None:
        """Advance the state machine from the current grasp point ``here``; ``held`` is the tracked point of
        what is carried, which the grasp point stays within ``self.held_reach + LOST_GRASP`` of."""
        aligned = np.linalg.norm(rotation_error(self.ik.hand_rotation(), self.rot)) < ALIGNED
        if self.phase is Phase.APPROACH and aligned and np.linalg.norm(here - pre) < AT_TARGET:
            self.phase = Phase.DESCEND
        elif self.phase is Phase.DESCEND and np.linalg.norm(here - grasp) < self.at_target:
            self.phase, self.closing_steps = Phase.CLOSE, 0
        elif self.phase is Phase.CLOSE:
            self.closing_steps += 1
            if self.closing_steps >= CLOSE_STEPS:
                self.phase = Phase.CARRY
        elif self.phase is Phase.CARRY and np.linalg.norm(here - held) > self.held_reach + LOST_GRASP:
            self.phase = Phase.APPROACH

    def _grasp_act(
        self,
        state: np.ndarray,
        grasp: np.ndarray,
        pre: np.ndarray,
        carry_to: Callable[[np.ndarray], np.ndarray],
        held: np.ndarray | None = None,
    ) -> np.ndarray:
        """One step: grasp at ``grasp`` coming from ``pre``, then move the grasp point to ``carry_to(here)``.

        ``held`` (default ``grasp``) is the tracked point of the carried thing: a tall box held near its top
        tilts in the fingers, so its grasp point moves about its centre while it is still held.
        """
        self.ik.load(unscale_q(state[: self.robot.num_dofs], self.robot))
        if self.rot is None:
            self.rot = self._orientation(self.ik.hand_rotation())
        here = self.ik.grasp_point()
        self._step_phase(here, grasp, pre, grasp if held is None else held)
        carrying = self.phase is Phase.CARRY
        pos = {Phase.APPROACH: pre, Phase.DESCEND: grasp, Phase.CLOSE: grasp}.get(self.phase)
        if carrying:
            pos = carry_to(here)
        rot = None if carrying and not self.keep_orientation_while_carrying else self.rot
        hand = self.hand.command(closed=self.phase in (Phase.CLOSE, Phase.CARRY))
        return self._act(state, pos, rot, hand, CARRY_MAX_STEP if carrying else MAX_CART_STEP)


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
    x, z = _unit(palm), _unit(fingers)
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
        axis = _unit(max(closing_axes, key=lambda a: abs(a[0])))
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


class PickPlacePolicy(_GraspPolicy):
    """Grasp the object's graspable part, then carry it so that the object's centre reaches a destination.

    ``destination(state)`` gives the place point: the goal height above the object (Pick) or the goal sphere
    (Move). The hand places its grasp point relative to the part (``hand.grasp_offset``: see
    :func:`held_near_top`, and :class:`AllegroGrasp` for a hooked part). Once the object is held, the hand
    orientation is left free: a top-down hand cannot reach the far, high goals of FrankaMove (the wrist would be
    out of reach).
    """

    keep_orientation_while_carrying = False

    def __init__(
        self,
        model: mujoco.MjModel,
        robot: RobotDescription,
        object_slice: slice,
        destination: Callable[[np.ndarray], np.ndarray],
        hand: ParallelGripper | AllegroGrasp,
        part: GraspPart,
    ) -> None:
        super().__init__(model, robot, hand)
        self.object_slice, self.destination = object_slice, destination
        self.offset = hand.grasp_offset(part)
        self.held_reach = float(np.linalg.norm(self.offset))
        self.closing_axes = part.closing_axes

    def _orientation(self, current: np.ndarray) -> np.ndarray:
        return self.hand.orientation(current, self.closing_axes)

    def __call__(self, state: np.ndarray) -> np.ndarray:
        obj = state[self.object_slice]
        offset = self.destination(state) - obj  # move the object there, wherever it sits in the grasp
        grasp = obj + self.offset
        # Above a tall object a pre-grasp point 0.1 m over the grasp point is out of the Franka's top-down reach.
        pre = grasp + (0.0, 0.0, max(APPROACH_HEIGHT - self.offset[2], APPROACH_CLEARANCE))
        return self._grasp_act(state, grasp, pre, lambda here: here + offset, held=obj)


class DrawerPolicy(_GraspPolicy):
    """Grasp the drawer handle from the front as ``hand`` does it, then pull the drawer open along +x."""

    at_target = 0.004  # the bar is only 14 mm deep: close the fingers only once they are well around it

    def __init__(
        self, model: mujoco.MjModel, robot: RobotDescription, handle_slice: slice, hand: ParallelGripper | AllegroGrasp
    ) -> None:
        super().__init__(model, robot, hand)
        self.handle_slice = handle_slice
        self.keep_orientation_while_carrying = hand.keep_orientation_while_pulling

    def _orientation(self, current: np.ndarray) -> np.ndarray:
        return self.hand.handle_orientation(current)

    def __call__(self, state: np.ndarray) -> np.ndarray:
        handle = state[self.handle_slice]
        # Aim just ahead of the handle, never of the hand: a target that runs away from a lagging drawer
        # would slide the fingers off the bar. The drawer stops at its limit.
        pull_to = handle + (PULL_LEAD, 0.0, 0.0)
        pre = handle + (self.hand.pre_pull, 0.0, 0.0)
        return self._grasp_act(state, handle, pre, lambda here: pull_to)


def _slice(start: int, width: int = 3) -> slice:
    return slice(start, start + width)


def _policy_factories(model: mujoco.MjModel, robot: RobotDescription) -> dict[str, Callable[[], _ArmPolicy]]:
    """Per-task factories; oracle slices follow the spec layouts (proprio prefix of 2 * num_dofs)."""
    p = 2 * robot.num_dofs
    goal = _slice(p + 3)  # reach oracle: hand point, goal, goal - hand
    factories = {
        "franka_reach": lambda: ReachPolicy(model, robot, goal),  # hand point = fingertip midpoint
        "kuka_reach": lambda: ReachPolicy(model, robot, goal, sites=robot.fingertip_sites[:1]),  # index tip
        "franka_cabinet": lambda: DrawerPolicy(model, robot, _slice(p + 6), ParallelGripper()),
    }
    if robot.name == "kuka" and mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, cabinet.NAMES.handle_site) >= 0:
        bar = AllegroGrasp(model, robot, KUKA_HANDLE_HALF_DIAGONAL)
        factories["kuka_cabinet"] = lambda: DrawerPolicy(model, robot, _slice(p + 15), bar)  # after palm, 4 tips
    if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, OBJECT) < 0:
        return factories
    part = grasp_part(model, OBJECT)
    # Franka oracle: left, right, object, ...; Kuka oracle: "palm", 4 tips, object, (goal), ...
    if robot.name == "kuka":
        hook = bool(part.top - part.centre[2] < C.KUKA_HOOK_HALF_HEIGHT)
        hand, obj, height = AllegroGrasp(model, robot, part.half_width, hook), p + 15, PICK_GOAL_HEIGHT
    else:
        hand, obj, height = ParallelGripper(), p + 6, PICK_GOAL_HEIGHT

    def pick_and_place(destination: Callable[[np.ndarray], np.ndarray]) -> Callable[[], _ArmPolicy]:
        return lambda: PickPlacePolicy(model, robot, _slice(obj), destination, hand, part)

    factories[f"{robot.name}_pick"] = pick_and_place(lambda s: np.array([s[obj], s[obj + 1], height]))
    factories[f"{robot.name}_move"] = pick_and_place(lambda s: s[_slice(obj + 3)])
    return factories


class ScriptedController:
    """One scripted policy per env of a :class:`~ttt_mc.envs.pixmc_env.PixMCEnv`, acting on the oracle state.

    ``controller(td)`` writes ``td["action"]`` from ``td["state"]``; call :meth:`reset` with the ids of envs
    that start a new episode.
    """

    def __init__(self, env: PixMCEnv) -> None:
        factories = _policy_factories(env.model, env.robot)
        if env.task.name not in factories:
            raise ValueError(f"no scripted controller for {env.task.name!r}; available: {sorted(factories)}")
        self.policies = [factories[env.task.name]() for _ in range(env.num_envs)]
        self.device = env.device
        self.reset()

    def reset(self, ids: Sequence[int] | None = None) -> None:
        for i in range(len(self.policies)) if ids is None else ids:
            self.policies[i].reset()

    def __call__(self, td: TensorDictBase) -> TensorDictBase:
        states = td["state"].detach().cpu().numpy().astype(np.float64)
        actions = np.stack([policy(s) for policy, s in zip(self.policies, states, strict=True)])
        td["action"] = torch.as_tensor(actions, dtype=torch.float32, device=self.device)
        return td


def run_scripted_episode(env: PixMCEnv, max_steps: int | None = None) -> np.ndarray:
    """Run one episode per env under :class:`ScriptedController`; (N,) bool success flags.

    An env's flag is read when its episode ends (any termination) or after ``max_steps`` (default: the
    episode length), whichever comes first; later steps of a finished env do not count.
    """
    controller = ScriptedController(env)
    td = env.reset()
    success = np.zeros(env.num_envs, dtype=bool)
    finished = np.zeros(env.num_envs, dtype=bool)
    for _ in range(max_steps or env.episode_length):
        td = env.step(controller(td))
        nxt = td["next"]
        done = nxt["done"].reshape(-1).cpu().numpy() & ~finished
        flags = nxt["success"].reshape(-1).cpu().numpy()
        success[done] = flags[done]
        finished |= done
        if finished.all():
            return success
        td = step_mdp(td)
    return success | (flags & ~finished)
