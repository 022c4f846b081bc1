"""Each Franka task can be solved: the scripted controller (privileged oracle state) meets the success rule.

The solvability runs are slow-marked (a few seconds each; 8 envs per task, 300 of the episode's steps); the
IK building blocks are checked directly.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ttt_mc.envs import make_env
from ttt_mc.envs.scripted import DifferentialIK, ScriptedController, run_scripted_episode

MIN_SUCCESS = 7 / 8  # the controller is reliable, not perfect: one slip in eight envs is tolerated


@pytest.mark.slow
@pytest.mark.parametrize("name", ["franka_reach", "franka_pick", "franka_move", "franka_cabinet"])
def test_scripted_controller_solves(name: str) -> None:
    env = make_env(name, 8, pixels=False, seed=0)
    success = run_scripted_episode(env, max_steps=300)
    assert success.mean() >= MIN_SUCCESS, f"{name}: scripted success {success.tolist()}"


@pytest.mark.slow
def test_a_do_nothing_policy_does_not_succeed() -> None:
    """Guards the check above: success must come from the controller, not from the reset."""
    env = make_env("franka_pick", 8, pixels=False, seed=0)
    td = env.reset()
    for _ in range(30):
        td = env.step(td.set("action", env.action_spec.zero()))["next"]
    assert not td["success"].any()


def test_controller_rejects_tasks_it_cannot_solve() -> None:
    env = make_env("franka_pick", 1, pixels=False)
    env.task = dataclasses.replace(env.task, name="NoSuchTask")
    with pytest.raises(ValueError, match="no scripted controller for 'NoSuchTask'"):
        ScriptedController(env)


def test_ik_jacobian_matches_finite_differences() -> None:
    """The grasp-point Jacobian used by the IK is the derivative of the fingertip midpoint."""
    env = make_env("franka_pick", 1, pixels=False)
    ik = DifferentialIK(env.model, env.robot)
    q = np.asarray(env.robot.default_qpos)
    ik.load(q)
    p0, jac = ik.grasp_point(), ik._jacobian(with_rotation=False)
    eps = 1e-6
    for j in range(jac.shape[1]):
        dq = np.zeros_like(q)
        dq[j] = eps
        ik.load(q + dq)
        np.testing.assert_allclose((ik.grasp_point() - p0) / eps, jac[:, j], atol=1e-4)


def test_ik_step_moves_the_grasp_point_towards_the_target() -> None:
    env = make_env("franka_pick", 1, pixels=False)
    ik = DifferentialIK(env.model, env.robot)
    q = np.asarray(env.robot.default_qpos, float)
    ik.load(q)
    start = ik.grasp_point()
    target = start + np.array([0.0, -0.01, -0.01])
    q[:7] += ik.delta_q(q, target)
    ik.load(q)
    assert np.linalg.norm(ik.grasp_point() - target) < 0.3 * np.linalg.norm(start - target)
