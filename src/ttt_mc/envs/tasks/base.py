"""The data-like definition of one PixMC task for one robot (a ``TaskSpec``), shared by all task families.

A task family file (reach.py, cabinet.py, ...) holds one ``TaskSpec`` per robot, written to read like the spec
section it implements: scene props, reset ranges, named reward terms (summed), the per-step success condition
and the success rule, extra termination, and the task part of the oracle state. The env (``pixmc_env.PixMCEnv``)
does everything common: action integration, proprioception, the robot reset noise, arm-contact and timeout
termination, the success counter, pixels.

Task functions read and write the simulation through ``BatchSim`` (``site_pos``, ``body_pos``, ``joint_qpos``,
``mocap_pos``, ``set_joint_qpos``, ``set_mocap_pos``...), always for all N envs at once (numpy, float64).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from enum import Enum
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from ttt_mc.envs.robot import RobotDescription

if TYPE_CHECKING:
    from ttt_mc.envs.sim import BatchSim

RewardTerm = Callable[["BatchSim", np.ndarray], np.ndarray]  # (sim, clipped action (N, A)) -> (N,)
Condition = Callable[["BatchSim"], np.ndarray]  # sim -> (N,) bool
PropReset = Callable[["BatchSim", np.ndarray, np.random.Generator], None]  # (sim, env ids, rng)


class SuccessRule(Enum):
    """How the per-step condition becomes the episode's success flag (spec 1.9 / 2.4)."""

    HOLD = "hold"  # held for SUCCESS_HOLD_STEPS consecutive steps at some point (sticky afterwards)
    ANY = "any"  # true at any step (FrankaMove)


@dataclass(frozen=True)
class TaskSpec:
    """One (robot, task) pair. Field names follow the spec's wording where it has one."""

    name: str
    add_robot: Callable[[mujoco.MjSpec], RobotDescription]
    add_props: Callable[[mujoco.MjSpec], None]
    episode_length: int
    reset_props: PropReset
    reward_terms: Mapping[str, RewardTerm]
    success: Condition
    task_state: Callable[[BatchSim], np.ndarray]  # (N, K): the oracle features after the proprio prefix
    task_state_dim: int
    success_rule: SuccessRule = SuccessRule.HOLD
    failure: Condition | None = None  # task-specific termination (object drop); arm contact/timeout are common
    # Task-specific make_env options: name -> function returning the task with that option applied (variants).
    options: Mapping[str, Callable[[TaskSpec, object], TaskSpec]] = field(default_factory=dict)

    def reward(self, sim: BatchSim, action: np.ndarray) -> np.ndarray:
        return sum(term(sim, action) for term in self.reward_terms.values())


def uniform_around(
    rng: np.random.Generator, center: tuple[float, ...], half_range: tuple[float, ...], n: int
) -> np.ndarray:
    """(n, d) samples of center + U(-half_range, half_range), independent per axis (PixMC's reset deltas)."""
    c, h = np.asarray(center), np.asarray(half_range)
    return c + rng.uniform(-1.0, 1.0, size=(n, len(c))) * h


def grasp_midpoint(sim: BatchSim) -> np.ndarray:
    """Franka 'hand pos': midpoint of the two fingertip grasp points (spec 1.7), (N, 3)."""
    left, right = (sim.site_pos(s) for s in sim.robot.fingertip_sites[:2])
    return 0.5 * (left + right)


def action_penalty(scale: float) -> RewardTerm:
    """-scale * sum(a^2) over all (clipped) action dims."""
    return lambda sim, action: -scale * np.sum(action**2, axis=1)
