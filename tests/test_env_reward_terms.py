"""Reward terms as data: scales in the TaskSpec and conf/task, each scaled term in the step output, and the
per-robot parameter blocks that the Franka and Kuka variants of a family share one builder through."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import torch
from omegaconf import OmegaConf
from tensordict import TensorDict
from torchrl.envs.utils import check_env_specs

from ttt_mc.envs import make_env
from ttt_mc.envs.pixmc_env import PixMCEnv
from ttt_mc.envs.tasks import TASKS, cabinet, pick, reach
from ttt_mc.envs.tasks.pick import OBJECT

CONF = Path(__file__).resolve().parents[1] / "conf" / "task"


def _random_steps(env, steps: int, seed: int = 0) -> list[TensorDict]:
    rng = np.random.default_rng(seed)
    td, out = env.reset(), []
    for _ in range(steps):
        td["action"] = torch.as_tensor(rng.uniform(-1, 1, (env.num_envs, env.robot.num_dofs)), dtype=torch.float32)
        td = env.step(td)
        out.append(td["next"].clone())
        td = td["next"]
    return out


@pytest.mark.parametrize("name", sorted(TASKS))
def test_reward_terms_are_in_the_spec_and_sum_to_the_reward(name):
    env = make_env(name, 2, pixels=False, seed=0)
    try:
        check_env_specs(env, seed=0)
        for nxt in _random_steps(env, 4):
            terms = nxt["reward_terms"]
            assert list(terms.keys()) == list(env.task.reward_terms)
            total = sum(term.double() for term in terms.values())
            torch.testing.assert_close(total, nxt["reward"].double(), rtol=1e-6, atol=1e-5)
        assert (env.reset()["reward_terms"] == 0).all()
    finally:
        env.close()


def test_reward_scales_override_scales_only_their_term():
    base, scaled = (
        make_env("franka_pick", 2, pixels=False, seed=3, object="mug", reward_scales=scales)
        for scales in (None, {"fingertip_dist_reward": 0.8, "action_penalty": 0})
    )
    try:
        expected = {**base.task.reward_scales, "fingertip_dist_reward": 0.8, "action_penalty": 0.0}
        assert scaled.task.reward_scales == expected
        a, b = _random_steps(base, 3)[-1]["reward_terms"], _random_steps(scaled, 3)[-1]["reward_terms"]
        torch.testing.assert_close(b["fingertip_dist_reward"], 10 * a["fingertip_dist_reward"])
        assert (a["action_penalty"] < 0).all() and (b["action_penalty"] == 0).all()
        for k in ("lift_bonus_reward", "height_dist_reward", "height_bonus_reward"):
            assert torch.equal(a[k], b[k])
    finally:
        base.close()
        scaled.close()


@pytest.mark.parametrize("scales", [{"dist_rewards": 1.0}, {"rot_reward": 1.0}])
def test_unknown_reward_term_lists_the_valid_ones(scales):
    with pytest.raises(ValueError, match=r"unknown reward term.*valid names: \['dist_reward', 'bonus_reward'"):
        make_env("franka_reach", 1, pixels=False, reward_scales=scales)


@pytest.mark.parametrize("value", ["big", None, float("nan"), True])
def test_reward_scale_must_be_a_finite_number(value):
    with pytest.raises(ValueError, match="reward scale 'dist_reward' must be a finite number"):
        make_env("franka_reach", 1, pixels=False, reward_scales={"dist_reward": value})


@pytest.mark.parametrize("name", sorted(TASKS))
def test_task_config_carries_the_spec_reward_scales(name):
    cfg = OmegaConf.load(CONF / f"{name}.yaml")
    assert OmegaConf.to_container(cfg.reward_scales) == dict(TASKS[name].reward_scales)


def test_task_state_dim_is_derived_from_the_layout():
    dims = {name: PixMCEnv(task, 1, pixels=False).observation_spec["state"].shape[-1] for name, task in TASKS.items()}
    assert dims == {  # the spec's oracle sizes (docs/pixmc_spec.md §0)
        "franka_reach": 27,
        "franka_cabinet": 34,
        "franka_pick": 34,
        "franka_move": 39,
        "kuka_reach": 55,
        "kuka_cabinet": 77,
        "kuka_pick": 77,
        "kuka_move": 82,
    }


# --- per-robot parameter blocks change only what they name ------------------------------------------------------
def test_reach_goal_init_moves_only_the_goal():
    offset = np.array([0.05, -0.1, 0.02])
    moved = dataclasses.replace(reach.FRANKA, goal_init=tuple(np.add(reach.FRANKA.goal_init, offset)))
    plain_env, moved_env = (
        PixMCEnv(reach.FRANKA_REACH, 3, pixels=False, seed=1),
        PixMCEnv(reach.reach_task(moved), 3, pixels=False, seed=1),
    )
    try:
        plain, shifted = _random_steps(plain_env, 5), _random_steps(moved_env, 5)
        for a, b in zip(plain, shifted, strict=True):
            assert torch.equal(a["proprio"], b["proprio"])  # the robot does not see the (visual-only) goal
            hand_a, hand_b = a["state"][:, 18:21], b["state"][:, 18:21]
            assert torch.equal(hand_a, hand_b)
            goal_a, goal_b = a["state"][:, 21:24].double(), b["state"][:, 21:24].double()
            torch.testing.assert_close(goal_b - goal_a, torch.as_tensor(offset).expand(3, 3), atol=1e-6, rtol=0)
        assert moved_env.task.reward_scales == plain_env.task.reward_scales
        assert moved_env.task.episode_length == plain_env.task.episode_length
    finally:
        plain_env.close()
        moved_env.close()


def test_pick_lift_threshold_changes_only_the_lift_terms():
    plain_task = pick.FRANKA_PICK
    strict_task = pick.pick_task(dataclasses.replace(pick.FRANKA, lift_threshold=0.02))
    envs = [PixMCEnv(task, 2, pixels=False, seed=0) for task in (plain_task, strict_task)]
    try:
        for env in envs:
            env.reset()
            pose = env.sim.joint_qpos(f"{OBJECT}_joint").copy()
            pose[:, 2] = pick.FRANKA.scene.z0 + 0.017  # between the two thresholds
            env.sim.set_joint_qpos(f"{OBJECT}_joint", np.arange(2), pose)
            env.sim.forward(np.arange(2))
        action = np.zeros((2, 9))
        plain, strict = (env.task.scaled_reward_terms(env.sim, action) for env in envs)
        assert set(plain) == set(strict)
        changed = {k for k in plain if not np.array_equal(plain[k], strict[k])}
        assert changed == {"lift_bonus_reward", "height_dist_reward"}
        assert (plain["lift_bonus_reward"] == 2.0).all() and (strict["lift_bonus_reward"] == 0).all()
        np.testing.assert_array_equal(envs[0].task.task_state(envs[0].sim), envs[1].task.task_state(envs[1].sim))
    finally:
        for env in envs:
            env.close()


def test_cabinet_palm_slot_adds_only_the_palm_prefix():
    with_palm = cabinet.cabinet_task(dataclasses.replace(cabinet.FRANKA, palm_slot=True))
    envs = [PixMCEnv(task, 2, pixels=False, seed=2) for task in (cabinet.FRANKA_CABINET, with_palm)]
    try:
        (a,), (b,) = (_random_steps(env, 1) for env in envs)
        assert b["state"].shape[-1] == a["state"].shape[-1] + 3
        palm = torch.tensor(envs[1].sim.body_pos(cabinet.LAST_PROP), dtype=torch.float32)
        assert torch.equal(b["state"][:, 18:21], palm)
        assert torch.equal(torch.cat([b["state"][:, :18], b["state"][:, 21:]], dim=1), a["state"])
        assert torch.equal(a["reward"], b["reward"])
    finally:
        for env in envs:
            env.close()
