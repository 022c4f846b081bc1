"""The per-task scripted policies and their grasp state machine, acting on one env's oracle state.

Each policy reads its targets by name from the oracle state (``layout["goal_pos"]``, ``layout["object_pos"]``, ...:
the env's ``state_layout``), turns them into a pose with a hand model (:mod:`~ttt_mc.envs.scripted.hands`) and moves
the arm there with :class:`~ttt_mc.envs.scripted.ik.DifferentialIK`.

A joint change ``dq`` becomes PixMC's delta-target action by aiming the drive target at ``q + LEAD * dq``: the
PD drive (kp 400, kd 80) lags by about kd/kp = 0.2 s, so a target only ``dq`` ahead would make the arm crawl.
"""

from __future__ import annotations

import enum
from collections.abc import Callable, Sequence

import mujoco
import numpy as np

from ttt_mc.envs.assets.objects import GraspPart
from ttt_mc.envs.robot import RobotDescription
from ttt_mc.envs.scripted.hands import Hand
from ttt_mc.envs.scripted.ik import (
    MAX_CART_STEP,
    NUM_ARM_JOINTS,
    DifferentialIK,
    TargetMirror,
    rotation_error,
    unscale_q,
)
from ttt_mc.envs.state_layout import StateLayout

CARRY_MAX_STEP = 0.008  # slower while holding something, so it does not slip out of the fingers
LEAD = 4.0  # drive target = q + LEAD * dq, compensating the PD drive's lag (see module docstring)
APPROACH_HEIGHT = 0.1  # pre-grasp point above the object's centre
APPROACH_CLEARANCE = 0.04  # ...but at least this far above the grasp point (a tall box, held near its top)
AT_TARGET = 0.012  # metres: close enough to move to the next phase
ALIGNED = 0.15  # radians: hand orientation close enough to descend
CLOSE_STEPS = 15  # control steps with the gripper closing before lifting (0.04 m at 0.0125 m/step + squeeze)
LOST_GRASP = 0.06  # metres between grasp point and object that means the object was dropped
PULL_LEAD = 0.02  # metres: how far ahead of the drawer handle the grasp point is aimed while pulling


class ArmPolicy:
    """Shared plumbing: joint positions from the oracle state, IK towards a pose, a hand command."""

    def __init__(
        self,
        model: mujoco.MjModel,
        robot: RobotDescription,
        layout: StateLayout,
        sites: Sequence[str] | None = None,
        posture: Sequence[float] | None = None,
    ) -> None:
        self.robot, self.layout = robot, layout
        self.ik = DifferentialIK(model, robot, sites, posture)
        self.mirror: TargetMirror | None = None

    def reset(self) -> None:
        self.mirror = None

    def joint_positions(self, state: np.ndarray) -> np.ndarray:
        """The robot's joint positions, unscaled from the state's ``joint_pos`` part."""
        return unscale_q(state[self.layout["joint_pos"]], self.robot)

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
        q = self.joint_positions(state)
        if self.mirror is None:  # first step of an episode: the env set its target to the reset q
            self.mirror = TargetMirror(self.robot, q)
        arm, fingers = slice(0, NUM_ARM_JOINTS), slice(NUM_ARM_JOINTS, None)
        act = self.mirror.action_towards(q[arm] + LEAD * self.ik.delta_q(q, pos, rot, max_step), arm)
        act[fingers] = hand if np.isscalar(hand) else self.mirror.action_towards(hand, fingers)[fingers]
        self.mirror.apply(act)
        return act


class ReachPolicy(ArmPolicy):
    """Move the grasp point onto the state's ``goal_pos``; orientation is left free. Works for any arm."""

    def __call__(self, state: np.ndarray) -> np.ndarray:
        return self._act(state, state[self.layout["goal_pos"]], None, 0.0)


class Phase(enum.Enum):
    APPROACH = "approach"
    DESCEND = "descend"
    CLOSE = "close"
    CARRY = "carry"


class _GraspPolicy(ArmPolicy):
    """Approach a pre-grasp point, move in, close the hand, then carry: the shared state machine.

    ``hand`` (``hands.ParallelGripper`` or ``hands.AllegroGrasp``) gives the IK sites, the preferred posture and
    the open/closed command; subclasses give the hand orientation (:meth:`_orientation`, chosen at the first
    step of an episode).
    """

    at_target = AT_TARGET  # grasp-point tolerance before closing
    keep_orientation_while_carrying = True
    held_reach = 0.0  # metres from the tracked point of the carried thing to where it is grasped

    def __init__(self, model: mujoco.MjModel, robot: RobotDescription, layout: StateLayout, hand: Hand) -> None:
        super().__init__(model, robot, layout, sites=hand.sites, posture=hand.posture)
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
        self.ik.load(self.joint_positions(state))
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


class PickPlacePolicy(_GraspPolicy):
    """Grasp the object's graspable part, then carry it so that the object's centre (the state's ``object_pos``)
    reaches a destination.

    ``destination(state)`` gives the place point: the goal height above the object (Pick) or the goal sphere
    (Move). The hand places its grasp point relative to the part (``hand.grasp_offset``: see
    ``hands.held_near_top``, and ``hands.AllegroGrasp`` for a hooked part). Once the object is held, the hand
    orientation is left free: a top-down hand cannot reach the far, high goals of FrankaMove (the wrist would be
    out of reach).
    """

    keep_orientation_while_carrying = False

    def __init__(
        self,
        model: mujoco.MjModel,
        robot: RobotDescription,
        layout: StateLayout,
        destination: Callable[[np.ndarray], np.ndarray],
        hand: Hand,
        part: GraspPart,
    ) -> None:
        super().__init__(model, robot, layout, hand)
        self.object, self.destination = layout["object_pos"], destination
        self.offset = hand.grasp_offset(part)
        self.held_reach = float(np.linalg.norm(self.offset))
        self.closing_axes = part.closing_axes

    def _orientation(self, current: np.ndarray) -> np.ndarray:
        return self.hand.orientation(current, self.closing_axes)

    def __call__(self, state: np.ndarray) -> np.ndarray:
        obj = state[self.object]
        offset = self.destination(state) - obj  # move the object there, wherever it sits in the grasp
        grasp = obj + self.offset
        # Above a tall object a pre-grasp point 0.1 m over the grasp point is out of the Franka's top-down reach.
        pre = grasp + (0.0, 0.0, max(APPROACH_HEIGHT - self.offset[2], APPROACH_CLEARANCE))
        return self._grasp_act(state, grasp, pre, lambda here: here + offset, held=obj)


class DrawerPolicy(_GraspPolicy):
    """Grasp the drawer handle (the state's ``handle_pos``) from the front as ``hand`` does it, then pull the
    drawer open along +x."""

    at_target = 0.004  # the bar is only 14 mm deep: close the fingers only once they are well around it

    def __init__(self, model: mujoco.MjModel, robot: RobotDescription, layout: StateLayout, hand: Hand) -> None:
        super().__init__(model, robot, layout, hand)
        self.handle = layout["handle_pos"]
        self.keep_orientation_while_carrying = hand.keep_orientation_while_pulling

    def _orientation(self, current: np.ndarray) -> np.ndarray:
        return self.hand.handle_orientation(current)

    def __call__(self, state: np.ndarray) -> np.ndarray:
        handle = state[self.handle]
        # Aim just ahead of the handle, never of the hand: a target that runs away from a lagging drawer
        # would slide the fingers off the bar. The drawer stops at its limit.
        pull_to = handle + (PULL_LEAD, 0.0, 0.0)
        pre = handle + (self.hand.pre_pull, 0.0, 0.0)
        return self._grasp_act(state, handle, pre, lambda here: pull_to)
