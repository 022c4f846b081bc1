"""Gymnasium registration (ttt_mc.envs.gym): gymnasium's checker, TorchRL's GymEnv, and the batched make_vec."""

import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from torchrl.envs import GymEnv
from torchrl.envs.utils import check_env_specs

import ttt_mc.envs.gym  # noqa: F401  (registers the tasks)
from ttt_mc.envs.gym import PixMCVectorEnv, gym_id
from ttt_mc.envs.tasks import TASKS


def test_registered_on_import_of_the_gym_module_only():
    code = (
        "import gymnasium, ttt_mc, ttt_mc.envs\n"
        "from ttt_mc.envs import make_env\n"
        "ours = lambda: sorted(k for k in gymnasium.registry if k.startswith('ttt_mc/'))\n"
        "assert ours() == [], ours()\n"
        "import ttt_mc.envs.gym\n"
        "print(' '.join(ours()))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == sorted(gym_id(name) for name in TASKS)
    assert "ttt_mc/FrankaReach-v0" in out and "ttt_mc/KukaMove-v0" in out


def test_gymnasium_env_checker_passes_on_a_pixel_env():
    env = gym.make("ttt_mc/FrankaReach-v0", image_size=32)
    try:
        check_env(env.unwrapped)
        obs, info = env.reset(seed=1)
        assert obs["pixels"].shape == (3, 32, 32) and obs["pixels"].dtype == np.uint8
        assert obs["proprio"].shape == (18,) and obs["state"].shape == (27,)
        assert set(info["reward_terms"]) == {"dist_reward", "bonus_reward", "action_penalty"}
        _, reward, _, _, info = env.step(env.action_space.sample())
        assert reward == pytest.approx(sum(info["reward_terms"].values()), rel=1e-5)
    finally:
        env.close()


@pytest.mark.parametrize("task_id, kwargs", [("ttt_mc/FrankaReach-v0", {}), ("ttt_mc/KukaPick-v0", {"object": "mug"})])
def test_torchrl_gymenv_passes_check_env_specs(task_id, kwargs):
    env = GymEnv(task_id, pixels=False, **kwargs)
    try:
        check_env_specs(env, seed=0)
    finally:
        env.close()


def test_an_action_of_the_wrong_shape_is_refused():
    envs = gym.make_vec("ttt_mc/FrankaReach-v0", num_envs=2, pixels=False)
    try:
        envs.reset(seed=0)
        with pytest.raises(ValueError, match=r"action must have shape \(2, 9\), got \(18,\)"):
            envs.step(np.zeros(18))
    finally:
        envs.close()


def test_unknown_keyword_is_a_type_error_naming_the_valid_ones():
    with pytest.raises(TypeError, match=r"unexpected keyword argument 'colour'.*'episode_length'"):
        gym.make("ttt_mc/FrankaReach-v0", pixels=False, colour="red")


def test_make_vec_is_one_batched_env_with_same_step_autoreset():
    envs = gym.make_vec("ttt_mc/FrankaMove-v0", num_envs=3, image_size=16, episode_length=3)
    try:
        assert isinstance(envs, PixMCVectorEnv) and envs._env.num_envs == 3  # one batched simulator
        obs, _ = envs.reset(seed=0)
        again, _ = envs.reset(seed=0)
        assert all(np.array_equal(obs[k], again[k]) for k in obs)
        assert obs["pixels"].shape == (3, 3, 16, 16) and obs["state"].shape == (3, 39)
        assert obs in envs.observation_space
        for _ in range(3):
            obs, reward, terminated, truncated, info = envs.step(envs.action_space.sample())
            assert reward.shape == (3,) and info["success"].shape == (3,)
            assert obs in envs.observation_space
        assert truncated.all() and not terminated.any() and info["_final_obs"].all()
        for i in range(3):  # the returned observation starts the next episode; the last one is kept aside
            assert not np.array_equal(info["final_obs"][i]["state"], obs["state"][i])
        assert (envs._env._progress == 0).all()
        _, _, _, truncated, info = envs.step(envs.action_space.sample())
        assert not truncated.any() and "final_obs" not in info
    finally:
        envs.close()


def test_make_vec_sync_mode_builds_single_envs():
    envs = gym.make_vec("ttt_mc/KukaReach-v0", num_envs=2, vectorization_mode="sync", pixels=False)
    try:
        obs, _ = envs.reset(seed=0)
        assert obs["state"].shape == (2, 55)
        obs, *_ = envs.step(envs.action_space.sample())
        assert obs["proprio"].shape == (2, 46)
    finally:
        envs.close()
