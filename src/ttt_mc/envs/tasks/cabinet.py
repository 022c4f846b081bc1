"""Cabinet family (spec 2.2 FrankaCabinet, 2.6 KukaCabinet): open the top drawer of a Sektion-like cabinet.

FrankaCabinet: Franka + cabinet (no table), cabinet at (0.05, 0, 0.45) + U(+-0.075, +-0.075, +-0.05), drawer
closed, the four props back in the drawer.
  h = handle grasp point, lf/rf = fingertips, lfd/rfd = max(|h - lf/rf|, 0.008), open = drawer opening,
  to_goal = 0.4 - open, around = 0.5 [(lf_z - h_z)(h_z - rf_z) > 0], leave = [lfd >= 0.04 or rfd >= 0.04]
  reward:   0.06 (1/(0.016 + lfd) + 1/(0.016 + rfd))        handle_dist_reward
            + 1.0 around                                      around_handle_reward
            + 2.0 * 0.5 [open > 0.01]                         open_bonus_reward
            + 6.0 open                                        goal_dist_reward
            + 3.0 around (1 - leave) open 2.0                 open_pose_reward
            + 2.0 * 0.5 [to_goal <= 0.1]                      goal_bonus_reward
            - 0.01 sum(a^2)                                   action_penalty
  success:  (1 - leave) open >= 0.32 held 10 consecutive steps;   episode: 500 steps
  failure:  none beyond the common arm contact (which includes arm-cabinet contact)
  oracle:   proprio(18) + lf(3) + rf(3) + h(3) + h - lf(3) + h - rf(3) + to_goal(1) = 34

The props are part of the scene and the reset (as in PixMC) but of no reward.

Departure (physics): like the Pick/Move scenes, the cabinet scene uses elliptic friction cones and
impratio 10 (``objects.use_grasp_contacts``). With MuJoCo's defaults, soft-contact creep lets the 14 mm handle
bar slide out of a pinch grasp under a sustained pull, so the drawer could hardly be opened by grasping.

``add_cabinet_scene``, ``reset_cabinet``, ``handle_pos`` and ``drawer_opening`` are robot-agnostic (Kuka).
"""

from __future__ import annotations

import mujoco
import numpy as np

from ttt_mc.envs.assets import cabinet, objects
from ttt_mc.envs.assets.franka import add_franka
from ttt_mc.envs.assets.kuka import add_kuka_self_colliding
from ttt_mc.envs.sim import BatchSim
from ttt_mc.envs.tasks.base import TaskSpec, action_penalty, uniform_around
from ttt_mc.envs.tasks.pick import fingertips, kuka_tip_dist_reward, kuka_tips

CABINET_POS_DELTA = (0.075, 0.075, 0.05)  # spec: cabinet_pos_delta
DRAWER_FULL_OPEN = cabinet.DRAWER_RANGE[1]  # 0.4 m: to_goal = 0.4 - open

FRANKA_FINGER_DIST_MIN = 0.008
FRANKA_DIST_EPS = 0.016
FRANKA_LEAVE_DIST = 0.04
FRANKA_OPEN_MIN = 0.01
FRANKA_GOAL_BONUS_TO_GOAL = 0.1
FRANKA_SUCCESS_OPEN = 0.8 * DRAWER_FULL_OPEN  # 0.32
HANDLE_DIST_REWARD_SCALE = 0.06
AROUND_HANDLE_REWARD_SCALE = 1.0
OPEN_BONUS_REWARD_SCALE = 2.0
GOAL_DIST_REWARD_SCALE = 6.0
OPEN_POSE_REWARD_SCALE = 3.0
GOAL_BONUS_REWARD_SCALE = 2.0
ACTION_PENALTY_SCALE = 0.01


def add_cabinet_scene(spec: mujoco.MjSpec) -> None:
    """The cabinet and its props, plus the contact settings a pinch grasp on its handle needs."""
    objects.use_grasp_contacts(spec)
    cabinet.add_cabinet(spec)


def reset_cabinet(sim: BatchSim, ids: np.ndarray, rng: np.random.Generator) -> None:
    """Randomise the cabinet position, close the drawer, put the props back in it at rest."""
    pos = uniform_around(rng, cabinet.CABINET_POS, CABINET_POS_DELTA, len(ids))
    sim.set_mocap_pos(cabinet.NAMES.body, ids, pos)
    sim.set_joint_qpos(cabinet.DRAWER_JOINT, ids, np.zeros((len(ids), 1)))
    props = objects.free_pose(cabinet.prop_positions(pos))  # (n, 4, 7)
    for k, name in enumerate(cabinet.NAMES.props):
        sim.set_joint_qpos(f"{name}_joint", ids, props[:, k])


def handle_pos(sim: BatchSim) -> np.ndarray:
    """Handle grasp point: drawer_top origin + (0.305, 0, 0.01) in the drawer frame (spec 1.7), (N, 3)."""
    return sim.site_pos(cabinet.NAMES.handle_site)


def drawer_opening(sim: BatchSim) -> np.ndarray:
    """How far the top drawer is out, (N,) metres."""
    return sim.joint_qpos(cabinet.DRAWER_JOINT)[:, 0]


def _handle_dists(sim: BatchSim) -> tuple[np.ndarray, np.ndarray]:
    h = handle_pos(sim)
    return tuple(np.maximum(np.linalg.norm(h - tip, axis=1), FRANKA_FINGER_DIST_MIN) for tip in fingertips(sim))


def _around(sim: BatchSim) -> np.ndarray:
    """0.5 when the fingertips straddle the handle vertically."""
    (left, right), hz = fingertips(sim), handle_pos(sim)[:, 2]
    return 0.5 * ((left[:, 2] - hz) * (hz - right[:, 2]) > 0)


def _at_handle(sim: BatchSim) -> np.ndarray:
    """1 - leave: both fingertips within 0.04 m of the handle."""
    lfd, rfd = _handle_dists(sim)
    return ((lfd < FRANKA_LEAVE_DIST) & (rfd < FRANKA_LEAVE_DIST)).astype(float)


def _handle_dist_reward(sim: BatchSim, action: np.ndarray) -> np.ndarray:
    lfd, rfd = _handle_dists(sim)
    return HANDLE_DIST_REWARD_SCALE * (1.0 / (FRANKA_DIST_EPS + lfd) + 1.0 / (FRANKA_DIST_EPS + rfd))


def _franka_cabinet_state(sim: BatchSim) -> np.ndarray:
    left, right = fingertips(sim)
    h = handle_pos(sim)
    to_goal = DRAWER_FULL_OPEN - drawer_opening(sim)
    return np.concatenate([left, right, h, h - left, h - right, to_goal[:, None]], axis=1)


FRANKA_CABINET = TaskSpec(
    name="franka_cabinet",
    add_robot=add_franka,
    add_props=add_cabinet_scene,
    episode_length=500,
    reset_props=reset_cabinet,
    reward_terms={
        "handle_dist_reward": _handle_dist_reward,
        "around_handle_reward": lambda sim, a: AROUND_HANDLE_REWARD_SCALE * _around(sim),
        "open_bonus_reward": lambda sim, a: OPEN_BONUS_REWARD_SCALE * 0.5 * (drawer_opening(sim) > FRANKA_OPEN_MIN),
        "goal_dist_reward": lambda sim, a: GOAL_DIST_REWARD_SCALE * drawer_opening(sim),
        "open_pose_reward": lambda sim, a: (
            OPEN_POSE_REWARD_SCALE * _around(sim) * _at_handle(sim) * drawer_opening(sim) * 2.0
        ),
        "goal_bonus_reward": lambda sim, a: (
            GOAL_BONUS_REWARD_SCALE * 0.5 * (DRAWER_FULL_OPEN - drawer_opening(sim) <= FRANKA_GOAL_BONUS_TO_GOAL)
        ),
        "action_penalty": action_penalty(ACTION_PENALTY_SCALE),
    },
    success=lambda sim: _at_handle(sim) * drawer_opening(sim) >= FRANKA_SUCCESS_OPEN,
    task_state=_franka_cabinet_state,
    task_state_dim=16,
)

TASKS = {FRANKA_CABINET.name: FRANKA_CABINET}


# --- KukaCabinet (spec 2.6) ---------------------------------------------------------------------------------
# KukaCabinet: FrankaCabinet's scene (contact settings included) and reset, with the self-colliding Kuka.
#   d_f = max(|h - tip_f|, 0.008) for f = index, middle, ring, thumb;  open = drawer opening
#   reward:   0.04 sum_{index, middle, ring} 1/(0.04 + d_f)       finger_dist_reward
#             + 0.08 / (0.04 + d_thumb)                         thumb_dist_reward
#             + 2.0 * 0.5 [open > 0.01]                         open_bonus_reward
#             + 6.0 open                                        goal_dist_reward
#             + 2.0 * 0.5 [open >= 0.3]                         goal_bonus_reward
#             - 0.01 sum(a^2)                                   action_penalty
#             (PixMC's around_handle and open_pose terms have scale 0.0 for the Kuka and are left out)
#   success:  open >= 0.32 held 10 consecutive steps. As in the code, being at the handle is NOT required.
#   failure:  none beyond the common arm contact;   episode: 500 steps
#   oracle:   proprio(46) + "palm"(3) + index, middle, ring, thumb(12) + h(3) + h - each tip(12)
#             + (0.4 - open)(1) = 77;  "palm" is PixMC's last rigid body, here the last prop (see pick.py)
KUKA_HANDLE_DIST_MIN = 0.008
# The drawer terms have FrankaCabinet's form and constants: the same functions are reused.
KUKA_DRAWER_TERMS = ("open_bonus_reward", "goal_dist_reward", "goal_bonus_reward", "action_penalty")
KUKA_SUCCESS_OPEN = 0.8 * DRAWER_FULL_OPEN  # 0.32
# PixMC creates the props row by row from the drawer offset (-0.045, -0.045): its last rigid body is the
# prop at (+0.045, +0.045). Found by offset, not by our creation order.
KUKA_PALM_PROP = cabinet.NAMES.props[int(np.argmax(cabinet.prop_positions(np.zeros(3))[:, :2].sum(axis=1)))]


def _kuka_cabinet_state(sim: BatchSim) -> np.ndarray:
    tips, h = kuka_tips(sim), handle_pos(sim)
    palm = sim.body_pos(KUKA_PALM_PROP)  # PixMC's "palm" bug: its last rigid body, the last prop created
    to_goal = DRAWER_FULL_OPEN - drawer_opening(sim)
    return np.concatenate([palm, *tips, h, *(h - tip for tip in tips), to_goal[:, None]], axis=1)


KUKA_CABINET = TaskSpec(
    name="kuka_cabinet",
    add_robot=add_kuka_self_colliding,
    add_props=add_cabinet_scene,
    episode_length=500,
    reset_props=reset_cabinet,
    reward_terms={
        **kuka_tip_dist_reward(handle_pos, KUKA_HANDLE_DIST_MIN),
        **{term: FRANKA_CABINET.reward_terms[term] for term in KUKA_DRAWER_TERMS},
    },
    success=lambda sim: drawer_opening(sim) >= KUKA_SUCCESS_OPEN,
    task_state=_kuka_cabinet_state,
    task_state_dim=31,
)

TASKS[KUKA_CABINET.name] = KUKA_CABINET
