"""Each Franka task can be solved: the scripted controller (privileged oracle state) meets the success rule.

Slow-marked (a few seconds each); 8 envs per task, 300 of the episode's steps.
"""

from __future__ import annotations

import dataclasses

import pytest

from ttt_mc.envs import make_env
from ttt_mc.envs.scripted import ScriptedController, run_scripted_episode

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
