"""Damped-least-squares IK for the scripted controllers, and a replay of the env's drive-target integration.

:class:`DifferentialIK` moves a grasp point (the mean of some robot sites, by default the fingertip grasp points)
to a position and, optionally, the hand to an orientation, by damped least squares on the arm joints. It uses
``mujoco.mj_jacSite``/``mj_jacBody`` on a private ``MjData`` into which the robot's joint positions are written
(kinematics only), so it needs nothing but the env's model and the joint positions, which the oracle state
carries (scaled) as its ``joint_pos`` part. The env integrates its drive target from the previous value;
:class:`TargetMirror` replays that integration so that a desired target can be turned into an action.
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np

from ttt_mc.envs import constants as C
from ttt_mc.envs.robot import RobotDescription

NUM_ARM_JOINTS = 7  # Franka and iiwa7 both list their 7 arm joints first
IK_DAMPING = 0.05  # DLS damping: bounds the step near singularities
ROT_WEIGHT = 0.3  # metres per radian when orientation and position errors are solved together
NULLSPACE_GAIN = 0.05  # pull towards a preferred posture in the Jacobian's null space
MAX_CART_STEP = 0.02  # metres: the position error used per step is clipped to this (a speed limit)


def unit_vector(v: Sequence[float]) -> np.ndarray:
    v = np.asarray(v, float)
    return v / np.linalg.norm(v)


def frame(approach: Sequence[float], closing: Sequence[float]) -> np.ndarray:
    """Hand rotation matrix whose local z is ``approach`` and local y is ``closing`` (the finger axis)."""
    z, y = unit_vector(approach), unit_vector(closing)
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
