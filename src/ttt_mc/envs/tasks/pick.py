"""Pick family (spec 2.3 FrankaPick, 2.7 KukaPick), plus the object scene and rewards shared with Move.

FrankaPick: lift the cube to the height 0.8.
  reset:    cube at (0.5 + U+-0.1, U+-0.2, 0.4225), upright, at rest
  reward:   lfo, rfo = max(|cube - left/right|, 0.02);  above = [cube_z - z0 > 0.015];  og_d = |0.8 - cube_z|
            0.08 (1/(0.04 + lfo) + 1/(0.04 + rfo)) + 4.0 * 0.5 above + 1.28 above / (0.04 + og_d)
            + 4.0 * 0.5 [og_d <= 0.04] - 0.01 sum(a^2)
  success:  og_d <= 0.25 (0.8 - 0.4) = 0.1 held 10 consecutive steps;   episode: 500 steps
  failure:  z0 - cube_z > 0.04 (dropped off the table)
  oracle:   proprio(18) + left(3) + right(3) + cube(3) + cube - left(3) + cube - right(3)
            + (0.8 - cube_z)(1) = 34

Options (make_env): ``object`` swaps the cube for a test-time object (``"box"``, ``"can"``, ``"mug"``,
``"banana"``; ``None``/``"cube"`` = the cube) and ``distractor`` adds a second, never-rewarded object that
differs from the cube in ``"color"``, ``"shape"`` or ``"size"``; it is rejection-sampled in the cube's reset
region so the two never overlap. For a swapped object, "cube position" is the object's bounding-box centre and
z0 is its own resting height, so the lift and drop thresholds mean the same as for the cube.

Departure (physics): elliptic friction cones and impratio 10 (``objects.use_grasp_contacts``), so that a
pinched object does not creep out of the fingers.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np

from ttt_mc.envs import constants as C
from ttt_mc.envs.assets import objects
from ttt_mc.envs.assets.franka import add_franka
from ttt_mc.envs.assets.kuka import add_kuka_self_colliding
from ttt_mc.envs.assets.scene import add_table
from ttt_mc.envs.sim import BatchSim
from ttt_mc.envs.tasks.base import RewardTerm, TaskSpec, action_penalty

TABLE_TOP = C.TABLE_CENTER[2] + C.TABLE_SIZE[2] / 2
OBJECT_POS_INIT = (0.5, 0.0)  # spec: object_pos_init (x, y)
OBJECT_POS_DELTA = (0.1, 0.2)  # spec: object_pos_delta
PLACEMENT_CLEARANCE = 0.02  # ours: gap kept between the target's and the distractor's footprints
OBJECT, DISTRACTOR = "object", "distractor"  # body names (free joints "<name>_joint")

FRANKA_GOAL_HEIGHT = 0.8
FRANKA_FINGER_DIST_MIN = 0.02  # fingertip distances are clamped to at least this
FRANKA_DIST_EPS = 0.04
FRANKA_LIFT_THRESHOLD = 0.015
FRANKA_FINGER_DIST_SCALE = 0.08
FRANKA_LIFT_BONUS_SCALE = 4.0
FRANKA_HEIGHT_DIST_SCALE = 1.28
FRANKA_HEIGHT_BONUS_SCALE = 4.0
FRANKA_HEIGHT_BONUS_RADIUS = 0.04
FRANKA_ACTION_PENALTY = 0.01
FRANKA_PICK_SUCCESS_RADIUS = 0.25 * (FRANKA_GOAL_HEIGHT - TABLE_TOP)  # = 0.1
FRANKA_DROP_THRESHOLD = 0.04


@dataclass(frozen=True)
class ObjectScene:
    """Which target object and distractor a Pick/Move task uses, and the robot's cube size."""

    cube_edge: float
    object: str | None = None
    distractor: str | None = None

    @property
    def target(self) -> objects.ObjectShape:
        return objects.target_shape(self.object, self.cube_edge)

    @property
    def distractor_shape(self) -> objects.ObjectShape | None:
        return None if self.distractor is None else objects.distractor_shape(self.distractor, self.cube_edge)

    @property
    def z0(self) -> float:
        """Resting height of the target's centre (object_z_init: 0.4225 for the Franka cube)."""
        return TABLE_TOP + self.target.half_height

    def validate(self) -> ObjectScene:
        """Raise ValueError now (at make_env) for an unknown object or distractor name."""
        _ = self.target, self.distractor_shape
        return self

    def add_props(self, spec: mujoco.MjSpec) -> None:
        """Table, the target body ``object`` and, if any, the body ``distractor`` (both free)."""
        objects.use_grasp_contacts(spec)
        add_table(spec)
        x, y = OBJECT_POS_INIT
        objects.add_free_object(spec, OBJECT, self.target, (x, y, self.z0))
        if (shape := self.distractor_shape) is not None:
            # parked beside the reset region until the first reset places it
            side = y + OBJECT_POS_DELTA[1] + shape.radius
            objects.add_free_object(spec, DISTRACTOR, shape, (x, side, TABLE_TOP + shape.half_height))

    def reset(self, sim: BatchSim, ids: np.ndarray, rng: np.random.Generator) -> None:
        """Target (and distractor) at uniform, non-overlapping xy in the reset region, upright, at rest."""
        bodies = {OBJECT: self.target}
        if self.distractor is not None:
            bodies[DISTRACTOR] = self.distractor_shape
        radii = [shape.radius for shape in bodies.values()]
        region = (OBJECT_POS_INIT, OBJECT_POS_DELTA, radii, PLACEMENT_CLEARANCE)
        xy = np.stack([objects.sample_separated_xy(rng, *region) for _ in ids])  # (n, bodies, 2)
        for k, (name, shape) in enumerate(bodies.items()):
            z = np.full((len(ids), 1), TABLE_TOP + shape.half_height)
            sim.set_joint_qpos(f"{name}_joint", ids, objects.free_pose(np.concatenate([xy[:, k], z], axis=1)))


def fingertips(sim: BatchSim) -> tuple[np.ndarray, np.ndarray]:
    """Left and right fingertip grasp points (spec 1.7), (N, 3) each."""
    left, right = sim.robot.fingertip_sites[:2]
    return sim.site_pos(left), sim.site_pos(right)


def object_pos(sim: BatchSim) -> np.ndarray:
    return sim.body_pos(OBJECT)


def fingertip_dist_reward(sim: BatchSim) -> np.ndarray:
    """1/(eps + max(d_left, 0.02)) + 1/(eps + max(d_right, 0.02)), d = fingertip-to-object distance."""
    obj = object_pos(sim)
    return sum(
        1.0 / (FRANKA_DIST_EPS + np.maximum(np.linalg.norm(obj - tip, axis=1), FRANKA_FINGER_DIST_MIN))
        for tip in fingertips(sim)
    )


def franka_object_rewards(scene: ObjectScene, goal_dist: Callable[[BatchSim], np.ndarray]) -> dict[str, RewardTerm]:
    """The FrankaPick/FrankaMove reward terms; only ``goal_dist`` (og_d) differs between the two."""

    def above(sim: BatchSim) -> np.ndarray:
        return (object_pos(sim)[:, 2] - scene.z0 > FRANKA_LIFT_THRESHOLD).astype(float)

    return {
        "fingertip_dist_reward": lambda sim, a: FRANKA_FINGER_DIST_SCALE * fingertip_dist_reward(sim),
        "lift_bonus_reward": lambda sim, a: FRANKA_LIFT_BONUS_SCALE * 0.5 * above(sim),
        "height_dist_reward": lambda sim, a: FRANKA_HEIGHT_DIST_SCALE * above(sim) / (FRANKA_DIST_EPS + goal_dist(sim)),
        "height_bonus_reward": lambda sim, a: (
            FRANKA_HEIGHT_BONUS_SCALE * 0.5 * (goal_dist(sim) <= FRANKA_HEIGHT_BONUS_RADIUS)
        ),
        "action_penalty": action_penalty(FRANKA_ACTION_PENALTY),
    }


def dropped(scene: ObjectScene, threshold: float) -> Callable[[BatchSim], np.ndarray]:
    """Failure: the object's centre fell more than ``threshold`` below its resting height (off the table)."""
    return lambda sim: scene.z0 - object_pos(sim)[:, 2] > threshold


def object_options(build: Callable[[ObjectScene], TaskSpec], scene: ObjectScene) -> dict:
    """make_env options ``object`` and ``distractor``: rebuild the task with that ``scene`` field replaced."""
    return {
        field: (lambda task, value, field=field: build(dataclasses.replace(scene, **{field: value}).validate()))
        for field in ("object", "distractor")
    }


def _height_dist(sim: BatchSim) -> np.ndarray:
    return np.abs(FRANKA_GOAL_HEIGHT - object_pos(sim)[:, 2])


def _franka_pick_state(sim: BatchSim) -> np.ndarray:
    left, right = fingertips(sim)
    obj = object_pos(sim)
    return np.concatenate([left, right, obj, obj - left, obj - right, FRANKA_GOAL_HEIGHT - obj[:, 2:]], axis=1)


FRANKA_SCENE = ObjectScene(objects.FRANKA_CUBE_EDGE)


def franka_pick(scene: ObjectScene = FRANKA_SCENE) -> TaskSpec:
    """FrankaPick with the given object scene (the plain task by default)."""
    return TaskSpec(
        name="franka_pick",
        add_robot=add_franka,
        add_props=scene.add_props,
        episode_length=500,
        reset_props=scene.reset,
        reward_terms=franka_object_rewards(scene, _height_dist),
        success=lambda sim: _height_dist(sim) <= FRANKA_PICK_SUCCESS_RADIUS,
        task_state=_franka_pick_state,
        task_state_dim=16,
        failure=dropped(scene, FRANKA_DROP_THRESHOLD),
        options=object_options(franka_pick, scene),
    )


FRANKA_PICK = franka_pick()
TASKS = {FRANKA_PICK.name: FRANKA_PICK}


# --- KukaPick (spec 2.7) and the Kuka helpers shared with KukaMove and KukaCabinet -------------------------
# KukaPick: lift the 6 cm cube to the height 0.8; the Kuka collides with itself here (collision filter 0).
#   reset:    cube at (0.5 + U+-0.1, U+-0.2, 0.43), upright, at rest
#   reward:   d_f = max(|cube - tip_f|, 0.03), f = index, middle, ring, thumb;  og_d = |0.8 - cube_z|;
#             above = [cube_z - z0 > 0.02]
#             0.04 sum_{index, middle, ring} 1/(0.04 + d_f) + 0.08 / (0.04 + d_thumb) + 4.0 * 0.5 above
#             + 1.28 above / (0.04 + og_d) + 4.0 * 0.5 [og_d <= 0.06] - 0.01 sum(a^2)
#   success:  og_d <= 0.1 held 10 consecutive steps;   episode: 500 steps
#   failure:  z0 - cube_z > 0.06
#   oracle:   proprio(46) + "palm"(3) + index, middle, ring, thumb(12) + cube(3) + cube - each tip(12)
#             + (0.8 - cube_z)(1) = 77
# The "palm" slot reproduces PixMC's bug (spec 1.7): it looks up a body "link_palm" that does not exist and so
# reads the env's last rigid body. That is the cube in KukaPick, the goal sphere in KukaMove and the last prop
# in KukaCabinet. With a distractor (our option) the slot keeps the target object, as without one.
KUKA_GOAL_HEIGHT = 0.8
KUKA_TIP_DIST_MIN = 0.03
KUKA_DIST_EPS = 0.04
KUKA_FINGER_DIST_SCALE = 0.04  # index, middle and ring each
KUKA_THUMB_DIST_SCALE = 0.08
KUKA_LIFT_THRESHOLD = 0.02
KUKA_LIFT_BONUS_SCALE = 4.0
KUKA_HEIGHT_DIST_SCALE = 1.28
KUKA_HEIGHT_BONUS_SCALE = 4.0
KUKA_HEIGHT_BONUS_RADIUS = 0.06
KUKA_ACTION_PENALTY = 0.01
KUKA_PICK_SUCCESS_RADIUS = 0.25 * (KUKA_GOAL_HEIGHT - TABLE_TOP)  # = 0.1
KUKA_DROP_THRESHOLD = 0.06


def kuka_tips(sim: BatchSim) -> list[np.ndarray]:
    """Index, middle, ring and thumb fingertip points (spec 1.7), (N, 3) each."""
    return [sim.site_pos(site) for site in sim.robot.fingertip_sites]


def kuka_tip_dist_reward(point: Callable[[BatchSim], np.ndarray], dist_min: float) -> dict[str, RewardTerm]:
    """The Kuka fingertip terms: 0.04 sum over index/middle/ring and 0.08 for the thumb of
    1/(0.04 + max(|point - tip|, dist_min))."""

    def inverse_dists(sim: BatchSim) -> list[np.ndarray]:
        dists = (np.linalg.norm(point(sim) - tip, axis=1) for tip in kuka_tips(sim))
        return [1.0 / (KUKA_DIST_EPS + np.maximum(d, dist_min)) for d in dists]

    return {
        "finger_dist_reward": lambda sim, a: KUKA_FINGER_DIST_SCALE * sum(inverse_dists(sim)[:3]),
        "thumb_dist_reward": lambda sim, a: KUKA_THUMB_DIST_SCALE * inverse_dists(sim)[3],
    }


def kuka_object_rewards(scene: ObjectScene, goal_dist: Callable[[BatchSim], np.ndarray]) -> dict[str, RewardTerm]:
    """The KukaPick/KukaMove reward terms; only ``goal_dist`` (og_d) differs between the two."""

    def above(sim: BatchSim) -> np.ndarray:
        return (object_pos(sim)[:, 2] - scene.z0 > KUKA_LIFT_THRESHOLD).astype(float)

    return {
        **kuka_tip_dist_reward(object_pos, KUKA_TIP_DIST_MIN),
        "lift_bonus_reward": lambda sim, a: KUKA_LIFT_BONUS_SCALE * 0.5 * above(sim),
        "height_dist_reward": lambda sim, a: KUKA_HEIGHT_DIST_SCALE * above(sim) / (KUKA_DIST_EPS + goal_dist(sim)),
        "height_bonus_reward": lambda sim, a: (
            KUKA_HEIGHT_BONUS_SCALE * 0.5 * (goal_dist(sim) <= KUKA_HEIGHT_BONUS_RADIUS)
        ),
        "action_penalty": action_penalty(KUKA_ACTION_PENALTY),
    }


def _kuka_height_dist(sim: BatchSim) -> np.ndarray:
    return np.abs(KUKA_GOAL_HEIGHT - object_pos(sim)[:, 2])


def _kuka_pick_state(sim: BatchSim) -> np.ndarray:
    tips, obj = kuka_tips(sim), object_pos(sim)
    palm = obj  # PixMC's "palm" bug: the last rigid body, here the cube
    to_goal = KUKA_GOAL_HEIGHT - obj[:, 2:]
    return np.concatenate([palm, *tips, obj, *(obj - tip for tip in tips), to_goal], axis=1)


KUKA_SCENE = ObjectScene(objects.KUKA_CUBE_EDGE)


def kuka_pick(scene: ObjectScene = KUKA_SCENE) -> TaskSpec:
    """KukaPick with the given object scene (the plain task by default)."""
    return TaskSpec(
        name="kuka_pick",
        add_robot=add_kuka_self_colliding,
        add_props=scene.add_props,
        episode_length=500,
        reset_props=scene.reset,
        reward_terms=kuka_object_rewards(scene, _kuka_height_dist),
        success=lambda sim: _kuka_height_dist(sim) <= KUKA_PICK_SUCCESS_RADIUS,
        task_state=_kuka_pick_state,
        task_state_dim=31,
        failure=dropped(scene, KUKA_DROP_THRESHOLD),
        options=object_options(kuka_pick, scene),
    )


KUKA_PICK = kuka_pick()
TASKS[KUKA_PICK.name] = KUKA_PICK
