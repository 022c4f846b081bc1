"""Move family (spec 2.4 FrankaMove): carry the cube to a goal sphere.

FrankaMove: FrankaPick's scene plus a (visual-only) goal sphere.
  reset:    cube as FrankaPick;  goal = (0.5, 0, 0.7) + U(+-0.1, +-0.2, +-0.1)
  reward:   FrankaPick's terms and constants, with og_d = |goal - cube| (3-D)
  success:  og_d <= 0.04 at ANY single step (sticky until reset). This follows the code, where ``successes``
            is set to 1 the first time and never binarised ("Goal reached TODO"); TASKS.md says 10 consecutive
            steps like the other tasks.
  failure:  cube dropped (z0 - cube_z > 0.04);   episode: 500 steps
  oracle:   proprio(18) + left(3) + right(3) + cube(3) + goal(3) + cube - left(3) + cube - right(3)
            + goal - cube(3) = 39

Options (make_env): ``object`` and ``distractor``, as for FrankaPick (see tasks/pick.py).
"""

from __future__ import annotations

import mujoco
import numpy as np

from ttt_mc.envs.assets.franka import add_franka
from ttt_mc.envs.assets.scene import add_goal
from ttt_mc.envs.sim import BatchSim
from ttt_mc.envs.tasks.base import SuccessRule, TaskSpec, uniform_around
from ttt_mc.envs.tasks.pick import (
    FRANKA_DROP_THRESHOLD,
    FRANKA_HEIGHT_BONUS_RADIUS,
    FRANKA_SCENE,
    ObjectScene,
    dropped,
    fingertips,
    franka_object_rewards,
    object_options,
    object_pos,
)

FRANKA_GOAL_INIT = (0.5, 0.0, 0.7)
FRANKA_GOAL_DELTA = (0.1, 0.2, 0.1)
FRANKA_MOVE_SUCCESS_RADIUS = FRANKA_HEIGHT_BONUS_RADIUS  # 0.04, the same radius as the bonus
GOAL = "goal"


def _goal_dist(sim: BatchSim) -> np.ndarray:
    return np.linalg.norm(sim.mocap_pos(GOAL) - object_pos(sim), axis=1)


def _franka_move_state(sim: BatchSim) -> np.ndarray:
    left, right = fingertips(sim)
    obj, goal = object_pos(sim), sim.mocap_pos(GOAL)
    return np.concatenate([left, right, obj, goal, obj - left, obj - right, goal - obj], axis=1)


def franka_move(scene: ObjectScene = FRANKA_SCENE) -> TaskSpec:
    """FrankaMove with the given object scene (the plain task by default)."""

    def add_props(spec: mujoco.MjSpec) -> None:
        scene.add_props(spec)
        add_goal(spec, FRANKA_GOAL_INIT)

    def reset_props(sim: BatchSim, ids: np.ndarray, rng: np.random.Generator) -> None:
        scene.reset(sim, ids, rng)
        sim.set_mocap_pos(GOAL, ids, uniform_around(rng, FRANKA_GOAL_INIT, FRANKA_GOAL_DELTA, len(ids)))

    return TaskSpec(
        name="franka_move",
        add_robot=add_franka,
        add_props=add_props,
        episode_length=500,
        reset_props=reset_props,
        reward_terms=franka_object_rewards(scene, _goal_dist),
        success=lambda sim: _goal_dist(sim) <= FRANKA_MOVE_SUCCESS_RADIUS,
        success_rule=SuccessRule.ANY,
        task_state=_franka_move_state,
        task_state_dim=21,
        failure=dropped(scene, FRANKA_DROP_THRESHOLD),
        options=object_options(franka_move, scene),
    )


FRANKA_MOVE = franka_move()
TASKS = {FRANKA_MOVE.name: FRANKA_MOVE}
