"""Reach family (spec 2.1 FrankaReach, 2.5 KukaReach; the KukaReach block is at the end).

FrankaReach: reach a goal sphere with the grasp midpoint.
  reset:    goal = (0.55, 0, 0.7) + U(+-0.2, +-0.3, +-0.2)
  reward:   0.08 / (0.04 + d) + 0.4 * 0.5 * [d <= 0.04] - 0.01 * sum(a^2),   d = |goal - hand|
  success:  d <= 0.04 held 10 consecutive steps;   episode: 200 steps
  oracle:   proprio(18) + hand(3) + goal(3) + goal - hand(3) = 27
"""

from __future__ import annotations

import mujoco
import numpy as np

from ttt_mc.envs.assets.franka import add_franka
from ttt_mc.envs.assets.kuka import add_kuka
from ttt_mc.envs.assets.scene import add_goal, add_table
from ttt_mc.envs.shifts import reach_options
from ttt_mc.envs.sim import BatchSim
from ttt_mc.envs.tasks.base import TaskSpec, action_penalty, grasp_midpoint, uniform_around

FRANKA_GOAL_INIT = (0.55, 0.0, 0.7)
FRANKA_GOAL_DELTA = (0.2, 0.3, 0.2)
FRANKA_DIST_EPS = 0.04
FRANKA_BONUS_RADIUS = 0.04
FRANKA_BONUS = 0.4 * 0.5  # spec writes 'bonus_reward_scale 0.4 * 0.5'
FRANKA_DIST_SCALE = 0.08
FRANKA_ACTION_PENALTY = 0.01


def _add_reach_props(spec: mujoco.MjSpec) -> None:
    add_table(spec)
    add_goal(spec, FRANKA_GOAL_INIT)


def _reset_goal(sim: BatchSim, ids: np.ndarray, rng: np.random.Generator) -> None:
    sim.set_mocap_pos("goal", ids, uniform_around(rng, FRANKA_GOAL_INIT, FRANKA_GOAL_DELTA, len(ids)))


def _goal_dist(sim: BatchSim) -> np.ndarray:
    return np.linalg.norm(sim.mocap_pos("goal") - grasp_midpoint(sim), axis=1)


def _franka_reach_state(sim: BatchSim) -> np.ndarray:
    hand, goal = grasp_midpoint(sim), sim.mocap_pos("goal")
    return np.concatenate([hand, goal, goal - hand], axis=1)


FRANKA_REACH = TaskSpec(
    name="franka_reach",
    add_robot=add_franka,
    add_props=_add_reach_props,
    episode_length=200,
    reset_props=_reset_goal,
    reward_terms={
        "dist_reward": lambda sim, a: FRANKA_DIST_SCALE / (FRANKA_DIST_EPS + _goal_dist(sim)),
        "bonus_reward": lambda sim, a: FRANKA_BONUS * (_goal_dist(sim) <= FRANKA_BONUS_RADIUS),
        "action_penalty": action_penalty(FRANKA_ACTION_PENALTY),
    },
    success=lambda sim: _goal_dist(sim) <= FRANKA_BONUS_RADIUS,
    task_state=_franka_reach_state,
    task_state_dim=9,
    options=reach_options(FRANKA_GOAL_INIT, FRANKA_GOAL_DELTA),
)

TASKS = {FRANKA_REACH.name: FRANKA_REACH}


# --- KukaReach (spec 2.5) -----------------------------------------------------------------------------------
# Reach the goal with the index fingertip point.
#   reset:    goal = (0.45, 0, 0.65) + U(+-0.2, +-0.3, +-0.2)  (the sphere is first spawned at (0.55, 0, 0.7))
#   reward:   0.08 / (0.04 + d) + 0.4 * 0.5 * [d <= 0.04] - 0.01 * sum(a^2) over 23 dims,  d = |goal - index|
#   success:  d <= 0.04 held 10 consecutive steps;   episode: 200 steps;   self-collision off (filter 1)
#   oracle:   proprio(46) + index(3) + goal(3) + goal - index(3) = 55
KUKA_GOAL_SPAWN = (0.55, 0.0, 0.7)
KUKA_GOAL_INIT = (0.45, 0.0, 0.65)
KUKA_GOAL_DELTA = (0.2, 0.3, 0.2)
KUKA_DIST_EPS = 0.04
KUKA_BONUS_RADIUS = 0.04
KUKA_BONUS = 0.4 * 0.5
KUKA_DIST_SCALE = 0.08
KUKA_ACTION_PENALTY = 0.01
KUKA_INDEX_SITE = "index_tip"


def _add_kuka_reach_props(spec: mujoco.MjSpec) -> None:
    add_table(spec)
    add_goal(spec, KUKA_GOAL_SPAWN)


def _reset_kuka_goal(sim: BatchSim, ids: np.ndarray, rng: np.random.Generator) -> None:
    sim.set_mocap_pos("goal", ids, uniform_around(rng, KUKA_GOAL_INIT, KUKA_GOAL_DELTA, len(ids)))


def _kuka_goal_dist(sim: BatchSim) -> np.ndarray:
    return np.linalg.norm(sim.mocap_pos("goal") - sim.site_pos(KUKA_INDEX_SITE), axis=1)


def _kuka_reach_state(sim: BatchSim) -> np.ndarray:
    index, goal = sim.site_pos(KUKA_INDEX_SITE), sim.mocap_pos("goal")
    return np.concatenate([index, goal, goal - index], axis=1)


KUKA_REACH = TaskSpec(
    name="kuka_reach",
    add_robot=add_kuka,
    add_props=_add_kuka_reach_props,
    episode_length=200,
    reset_props=_reset_kuka_goal,
    reward_terms={
        "dist_reward": lambda sim, a: KUKA_DIST_SCALE / (KUKA_DIST_EPS + _kuka_goal_dist(sim)),
        "bonus_reward": lambda sim, a: KUKA_BONUS * (_kuka_goal_dist(sim) <= KUKA_BONUS_RADIUS),
        "action_penalty": action_penalty(KUKA_ACTION_PENALTY),
    },
    success=lambda sim: _kuka_goal_dist(sim) <= KUKA_BONUS_RADIUS,
    task_state=_kuka_reach_state,
    task_state_dim=9,
    options=reach_options(KUKA_GOAL_INIT, KUKA_GOAL_DELTA),
)

TASKS[KUKA_REACH.name] = KUKA_REACH
