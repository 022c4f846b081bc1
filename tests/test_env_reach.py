"""FrankaReach through the TorchRL env: specs, reward, success counter, control, termination, resets."""

from contextlib import closing

import numpy as np
import pytest
import torch
from tensordict import TensorDict
from torchrl.collectors import Collector
from torchrl.envs.utils import check_env_specs

from ttt_mc.envs import TASK_NAMES, make_env
from ttt_mc.envs import constants as C
from ttt_mc.envs.tasks.base import grasp_midpoint

SMALL = 32


def _step(env, action):
    """One env step with the same action in every env; returns the "next" tensordict."""
    a = torch.as_tensor(np.asarray(action), dtype=torch.float32).expand(env.num_envs, -1).clone()
    return env.step(TensorDict({"action": a}, batch_size=env.batch_size))["next"]


def _zero(env):
    return np.zeros(env.robot.num_dofs)


def _place_at_default(env):
    """Deterministic start: every env at the default pose, at rest."""
    ids = np.arange(env.num_envs)
    q = np.tile(env.robot.default_qpos, (env.num_envs, 1))
    env.sim.set_robot_state(ids, q)
    env._targets[:] = q
    env.sim.forward(ids)


def _put_goal(env, offset):
    ids = np.arange(env.num_envs)
    env.sim.set_mocap_pos("goal", ids, grasp_midpoint(env.sim) + np.asarray(offset))
    env.sim.forward(ids)


@pytest.fixture
def state_env():
    env = make_env("franka_reach", num_envs=2, pixels=False, seed=0)
    env.reset()
    yield env
    env.close()


def test_check_env_specs_with_pixels():
    env = make_env("franka_reach", num_envs=2, image_size=SMALL, seed=0)
    check_env_specs(env)
    td = env.reset()
    assert td["pixels"].shape == (2, 3, SMALL, SMALL) and td["pixels"].dtype == torch.uint8
    assert td["proprio"].shape == (2, 18) and td["state"].shape == (2, 27)
    assert td["success"].dtype == torch.bool and not td["success"].any()
    env.close()


def test_reward_matches_hand_computation(state_env):
    env = state_env
    _place_at_default(env)
    _put_goal(env, (0.0, 0.0, 0.03))
    action = np.zeros(9)
    action[7:] = 1.0  # both fingers open symmetrically: the grasp midpoint stays put
    out = _step(env, action)
    d = np.linalg.norm(env.sim.mocap_pos("goal") - grasp_midpoint(env.sim), axis=1)
    expected = 0.08 / (0.04 + d) + 0.4 * 0.5 * (d <= 0.04) - 0.01 * np.sum(action**2)
    assert np.all(d < 0.04)
    np.testing.assert_allclose(out["reward"].numpy().ravel(), expected, rtol=1e-5)
    _put_goal(env, (0.1, 0.0, 0.0))
    out = _step(env, _zero(env))
    d = np.linalg.norm(env.sim.mocap_pos("goal") - grasp_midpoint(env.sim), axis=1)
    np.testing.assert_allclose(out["reward"].numpy().ravel(), 0.08 / (0.04 + d), rtol=1e-5)


def test_state_layout(state_env):
    env = state_env
    out = _step(env, _zero(env))
    state, hand, goal = out["state"].numpy(), grasp_midpoint(env.sim), env.sim.mocap_pos("goal")
    np.testing.assert_allclose(state[:, :18], out["proprio"].numpy())
    np.testing.assert_allclose(state[:, 18:21], hand, atol=1e-6)
    np.testing.assert_allclose(state[:, 21:24], goal, atol=1e-6)
    np.testing.assert_allclose(state[:, 24:27], goal - hand, atol=1e-6)
    lo, hi = env.sim.lower, env.sim.upper
    np.testing.assert_allclose(state[:, :9], 2 * (env.sim.q - lo) / (hi - lo) - 1, atol=1e-6)


def test_success_needs_ten_consecutive_steps_and_sticks(state_env):
    env = state_env
    _place_at_default(env)
    _put_goal(env, (0.0, 0.0, 0.0))
    flags = [bool(_step(env, _zero(env))["success"][0]) for _ in range(C.SUCCESS_HOLD_STEPS)]
    assert flags == [False] * (C.SUCCESS_HOLD_STEPS - 1) + [True]
    _put_goal(env, (0.3, 0.0, 0.0))
    assert _step(env, _zero(env))["success"][0]  # sticky once reached
    assert not env.reset()["success"].any()


def test_success_counter_resets_on_a_miss(state_env):
    env = state_env
    env._success_count[:] = 0
    for hit in [True] * 9 + [False] + [True] * 9:
        env._update_success(np.array([hit, True]))
    assert not env.success[0] and env.success[1]


def test_action_integrates_from_previous_target_and_clamps(state_env):
    env = state_env
    _place_at_default(env)
    before = env._targets.copy()
    action = np.linspace(-1, 1, 9)
    _step(env, action)
    step = C.ACTION_SCALE * C.CONTROL_DT * np.asarray(env.robot.speed_scale) * action
    expected = np.clip(before + step, env.sim.lower, env.sim.upper)
    np.testing.assert_allclose(env._targets, expected)
    assert np.isclose(step[-1], 0.0125)
    for _ in range(3):
        _step(env, np.full(9, 2.0))  # out-of-range actions are clipped to 1
    assert np.all(env._targets[:, 7:] == 0.04)  # fingers clamped at their upper limit
    arm = np.clip(before[:, :7] + step[:7] + 3 * 0.125, env.sim.lower[:7], env.sim.upper[:7])
    np.testing.assert_allclose(env._targets[:, :7], arm)


def test_timeout_truncates_after_exactly_episode_length_steps():
    env = make_env("franka_reach", num_envs=2, pixels=False, seed=0, episode_length=5)
    env.reset()
    truncated = [bool(_step(env, _zero(env))["truncated"][0]) for _ in range(5)]
    assert truncated == [False] * 4 + [True]
    assert env.episode_length == 5 and make_env("franka_reach", pixels=False).episode_length == 200


def test_arm_contact_terminates(state_env):
    env = state_env
    _place_at_default(env)
    push = np.zeros(9)
    push[[1, 3]] = 1.0  # shoulder and elbow down into the table
    terminated = False
    for _ in range(60):
        out = _step(env, push)
        terminated = bool(out["terminated"][0])
        if terminated:
            break
    assert terminated and out["done"][0] and not out["truncated"][0]
    assert env.sim.arm_contact()[0]


def test_reset_noise_is_bounded_and_clamped():
    env = make_env("franka_reach", num_envs=256, pixels=False, seed=3)
    env.reset()
    q, default = env.sim.q, np.asarray(env.robot.default_qpos)
    assert np.all(np.abs(q - default) <= C.RESET_NOISE + 1e-9)
    assert np.all((q >= env.sim.lower) & (q <= env.sim.upper))
    fingers = q[:, 7:]
    assert 0.3 < np.mean(fingers == 0.04) < 0.7  # default 0.035 + U(+-0.125) hits the 0.04 limit ~48%
    assert np.all(env.sim.qd == 0) and np.array_equal(env._targets, q)
    goal = env.sim.mocap_pos("goal")
    assert np.all(np.abs(goal - (0.55, 0.0, 0.7)) <= (0.2, 0.3, 0.2))
    assert goal.std(axis=0).min() > 0.05


def test_partial_reset_only_touches_masked_envs(state_env):
    env = state_env
    for _ in range(3):
        last = _step(env, np.full(9, 0.5))
    q_before = env.sim.q.copy()
    env.reset(last.clone().set("_reset", torch.tensor([[True], [False]])))
    assert env._progress.tolist() == [0, 3]
    np.testing.assert_array_equal(env.sim.q[1], q_before[1])
    assert not np.allclose(env.sim.q[0], q_before[0])


def test_seeded_envs_repeat_and_other_seeds_differ():
    def first_states(seed: int) -> tuple[torch.Tensor, torch.Tensor]:
        with closing(make_env("franka_reach", num_envs=3, pixels=False, seed=seed)) as env:
            reset = env.reset()
            stepped = env.step(reset.set("action", torch.full((3, 9), 0.5)))["next"]
            return reset["state"], stepped["state"]

    same, again, other = first_states(7), first_states(7), first_states(8)
    for a, b in zip(same, again, strict=True):
        torch.testing.assert_close(a, b)
    reset, other_reset = same[0], other[0]
    assert not torch.allclose(reset, other_reset), "another seed gives other reset noise and goals"
    assert not torch.allclose(reset[0], reset[1]), "the copies of one env are not reset alike"


@pytest.mark.slow
def test_render_workers_match_single_process():
    envs = [make_env("franka_reach", num_envs=4, image_size=SMALL, seed=5, num_workers=w) for w in (1, 2)]
    outs = [[env.reset()] for env in envs]
    actions = torch.rand(3, 4, 9) * 2 - 1
    for env, out in zip(envs, outs, strict=True):
        for a in actions:
            out.append(env.step(out[-1].set("action", a.clone()))["next"])
    for o1, o2 in zip(*outs, strict=True):
        torch.testing.assert_close(o1["pixels"], o2["pixels"])
        torch.testing.assert_close(o1["state"], o2["state"])
    assert outs[0][-1]["pixels"].float().std() > 10  # real pictures, not blank buffers
    for env in envs:
        env.close()


def test_make_env_rejects_bad_arguments():
    assert "franka_reach" in TASK_NAMES
    with pytest.raises(ValueError, match="franka_reach"):
        make_env("franka_reech")
    with pytest.raises(ValueError, match="colour"):
        make_env("franka_reach", colour="red")
    with pytest.raises(ValueError, match="num_envs"):
        make_env("franka_reach", num_envs=0)
    with pytest.raises(ValueError, match="image_size"):
        make_env("franka_reach", image_size=-1)
    with pytest.raises(ValueError, match="episode_length"):
        make_env("franka_reach", episode_length=0)


def test_collector_auto_resets_finished_envs():
    env = make_env("franka_reach", num_envs=2, image_size=SMALL, seed=0, episode_length=3)
    collector = Collector(env, policy=None, frames_per_batch=2 * 7, total_frames=2 * 7)
    batch = next(iter(collector))
    collector.shutdown()
    truncated = batch["next", "truncated"][..., 0]
    assert truncated[0].nonzero().ravel().tolist() == [2, 5]
    # the step after a truncation starts from a fresh reset: progress restarted, new goal
    goal = batch["state"][0, :, 21:24]
    assert not torch.allclose(goal[2], goal[3]) and torch.allclose(goal[3], goal[4])
    assert batch["pixels"].shape == (2, 7, 3, SMALL, SMALL)


def test_overview_camera_and_bad_camera_name():
    env = make_env("franka_reach", num_envs=1, image_size=SMALL, seed=0)
    env.reset()
    picture = env.render_camera("overview", 48)
    assert picture.shape == (48, 48, 3) and picture.std() > 10
    with pytest.raises(ValueError, match="overview"):
        env.render_camera("nope")
    env.close()


@pytest.mark.parametrize("task", ["franka_reach", "kuka_reach"])
def test_oracle_goal_in_view_hides_only_the_unseen_goal(task):
    views = (None, "in_view", "hidden")
    envs = {view: make_env(task, num_envs=2, pixels=False, seed=0, oracle_goal=view) for view in views}
    out = {}
    for view, env in envs.items():
        with closing(env):
            env.reset()
            pos, axes = env.sim.camera_pose(env.robot.camera)
            ahead, behind = pos[0] - 0.4 * axes[0][:, 2], pos[1] + 0.4 * axes[1][:, 2]
            env.sim.set_mocap_pos("goal", np.arange(2), np.stack([ahead, behind]))
            env.sim.forward(np.arange(2))
            out[view] = _step(env, _zero(env))
    plain, hidden = out[None], out["in_view"]
    goal_part = slice(envs[None].robot.num_dofs * 2 + 3, None)  # goal and goal - hand, after proprio and hand
    np.testing.assert_array_equal(hidden["state"][0], plain["state"][0])  # seen: the plain oracle state
    np.testing.assert_array_equal(hidden["state"][1, : goal_part.start], plain["state"][1, : goal_part.start])
    assert (hidden["state"][1, goal_part] == 0).all() and (plain["state"][1, goal_part] != 0).all()
    np.testing.assert_array_equal(hidden["reward"], plain["reward"])
    blind = out["hidden"]
    assert (blind["state"][:, goal_part] == 0).all()
    np.testing.assert_array_equal(blind["state"][:, : goal_part.start], plain["state"][:, : goal_part.start])
    with pytest.raises(ValueError, match="unknown oracle_goal 'always'"):
        make_env(task, num_envs=1, pixels=False, oracle_goal="always")
