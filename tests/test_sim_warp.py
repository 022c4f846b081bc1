"""The MuJoCo Warp backend on warp's CPU device follows the MuJoCo backend: from the same start and the same drive
targets, the same states, rewards and success within float32 tolerances; its wrist frames match EGL's; the
TorchRL env on it follows the env on MuJoCo, every task's scripted controller succeeds on it, a pixel run trains,
and the test-time shifts change its frames as they say.

The sim comparison (3 worlds, 20 control steps) and the scripted controllers (4 envs, 80-300 steps) run for all eight
tasks (contacts, elliptic cones, the drawer's props, both robots); the rest on FrankaReach. Warp compiles its
kernels once per model (cached in warp's kernel cache, docs/warp.md gives the cold and warm cost); the shifted
scenes reuse the reach scene's kernels (the renderer's are rebuilt for a new headlight).
"""

from __future__ import annotations

import numpy as np
import pytest
import torch
from hydra import compose, initialize_config_dir

pytest.importorskip("mujoco_warp")

from scripted_episode import run_scripted_episode  # noqa: E402
from test_env_solvability import MIN_SUCCESS, SOLVE_STEPS  # noqa: E402

from ttt_mc._paths import config_dir  # noqa: E402
from ttt_mc.assembly.config import validate_config  # noqa: E402
from ttt_mc.envs import make_env  # noqa: E402
from ttt_mc.envs.pixmc_env import build_model  # noqa: E402
from ttt_mc.envs.render import FrameRenderer  # noqa: E402
from ttt_mc.envs.sim import BatchSim  # noqa: E402
from ttt_mc.envs.tasks import TASKS  # noqa: E402
from ttt_mc.sim_warp.backend import WarpBackend  # noqa: E402
from ttt_mc.sim_warp.render import WarpCameraRenderer  # noqa: E402
from ttt_mc.sim_warp.sim import WarpSim  # noqa: E402
from ttt_mc.training import train  # noqa: E402

NUM_WORLDS, STEPS, FRAME_SIZE = 3, 20, 64
# float32 against float64 over 20 control steps (80 physics steps), measured worst over the eight tasks: 7e-6 rad,
# 1.6e-4 rad/s (kuka_reach), oracle state 8e-7 m (KukaCabinet aside, below), reward 4e-6 (per task in docs/warp.md)
JOINT_ATOL, VELOCITY_ATOL, STATE_ATOL, REWARD_ATOL = 1e-4, 1e-3, 1e-4, 1e-4
# KukaCabinet's oracle state holds a prop's position (its palm slot reads the last prop in the drawer): in the first
# control step after a reset, the prop that starts pressed into the drawer floor is pushed out 3e-4 m further on
# warp (a contact solve, not float32 rounding); the gap shrinks to 2e-7 m by step 14 as both settle. Not within
# the float32 tolerance, so this case alone has its own, stated.
STATE_ATOL_OF = {"kuka_cabinet": 5e-4}
MIN_PSNR_DB = 28.0  # measured 32-34 dB at 64 px: the ray tracer's shading differs a little from OpenGL's
MIN_MASK_IOU = 0.9  # the goal sphere, about 220 pixels of 4096


def reset(sim, task, ids: np.ndarray, seed: int) -> None:
    """The env's reset of ``ids`` (robot noise, the task's props), drawn from ``seed``: alike for both backends."""
    rng = np.random.default_rng(seed)
    robot = sim.robot
    noise = rng.uniform(-0.125, 0.125, size=(len(ids), robot.num_dofs))
    sim.set_robot_state(ids, np.clip(np.asarray(robot.default_qpos) + noise, sim.lower, sim.upper))
    task.reset_props(sim, ids, rng)
    sim.forward(ids)


@pytest.fixture(scope="module", params=sorted(TASKS))
def pair(request):
    """(task, MuJoCo sim, Warp sim) of one task, both reset alike."""
    task = TASKS[request.param]
    model, robot = build_model(task)
    sims = BatchSim(model, robot, NUM_WORLDS), WarpSim(model, robot, NUM_WORLDS, device="cpu")
    for sim in sims:
        reset(sim, task, np.arange(NUM_WORLDS), seed=0)
    return task, *sims


def as_numpy(value) -> np.ndarray:
    return value.cpu().numpy() if isinstance(value, torch.Tensor) else np.asarray(value)


def assert_follow(task, mj: BatchSim, warp: WarpSim, action: np.ndarray) -> None:
    np.testing.assert_allclose(as_numpy(warp.q), mj.q, atol=JOINT_ATOL)
    np.testing.assert_allclose(as_numpy(warp.qd), mj.qd, atol=VELOCITY_ATOL)
    state_atol = STATE_ATOL_OF.get(task.name, STATE_ATOL)
    np.testing.assert_allclose(as_numpy(task.task_state(warp)), task.task_state(mj), atol=state_atol)
    warp_reward = task.reward(warp, torch.as_tensor(action, dtype=torch.float32))
    np.testing.assert_allclose(as_numpy(warp_reward), task.reward(mj, action), atol=REWARD_ATOL)
    np.testing.assert_array_equal(as_numpy(task.success(warp)), task.success(mj))
    np.testing.assert_array_equal(as_numpy(warp.arm_contact()), mj.arm_contact())


def test_warp_follows_mujoco_from_the_same_start_under_the_same_actions(pair):
    task, mj, warp = pair
    assert isinstance(warp.q, torch.Tensor) and warp.q.dtype == torch.float32 and warp.q.device.type == "cpu"
    rng = np.random.default_rng(1)
    targets = mj.q.copy()
    speed = (1 / 60) * 7.5 * np.asarray(mj.robot.speed_scale)
    for step in range(STEPS):
        action = rng.uniform(-1, 1, size=(NUM_WORLDS, mj.robot.num_dofs))
        targets = np.clip(targets + speed * action, mj.lower, mj.upper)
        mj.step(targets)
        warp.step(targets)
        assert_follow(task, mj, warp, action)
        if step == STEPS // 2:  # a partial reset: world 1 starts anew, the others go on untouched
            for sim in (mj, warp):
                reset(sim, task, np.array([1]), seed=2)
            targets[1] = mj.q[1]
            assert_follow(task, mj, warp, action)
    assert not warp.contacts_overflowed() and not as_numpy(warp.unstable_envs()).any()


def test_a_non_finite_world_is_unstable(pair):
    _, _, warp = pair
    saved = warp._qvel[1, 0].item()
    warp._qvel[1, 0] = float("nan")
    try:
        np.testing.assert_array_equal(as_numpy(warp.unstable_envs()), [False, True, False])
    finally:
        warp._qvel[1, 0] = saved


def goal_mask(frames: np.ndarray) -> np.ndarray:
    """(N, H, W) bool: the goal sphere's green (C.GOAL_RGBA, lit) in (N, H, W, 3) uint8 frames."""
    r, g, b = (frames[..., k].astype(int) for k in range(3))
    return (g > r + 30) & (g > b + 60)


def test_wrist_frames_match_egl():
    task = TASKS["franka_reach"]
    model, robot = build_model(task)
    mj, warp = BatchSim(model, robot, NUM_WORLDS), WarpSim(model, robot, NUM_WORLDS, device="cpu")
    for sim in (mj, warp):
        reset(sim, task, np.arange(NUM_WORLDS), seed=3)
    pos, axes = mj.camera_pose(robot.camera)
    off_centre = np.array([[0.0, 0.0, 0.0], [0.02, 0.0, 0.0], [0.0, 0.02, 0.0]])  # in the camera's x, y
    goal = pos - 0.12 * axes[:, :, 2] + np.einsum("nij,nj->ni", axes, off_centre)
    for sim in (mj, warp):  # the goal in front of the camera, a little off centre in worlds 1 and 2
        sim.set_mocap_pos("goal", np.arange(NUM_WORLDS), goal)
        sim.forward(np.arange(NUM_WORLDS))
    renderer = WarpCameraRenderer(warp, robot.camera, FRAME_SIZE)
    renderer.render()
    pixels = renderer.frames()
    assert pixels.shape == (NUM_WORLDS, 3, FRAME_SIZE, FRAME_SIZE) and pixels.dtype == torch.uint8
    assert pixels.device.type == "cpu"
    egl = np.empty((NUM_WORLDS, FRAME_SIZE, FRAME_SIZE, 3), np.uint8)
    renderer = FrameRenderer(model, robot.camera, FRAME_SIZE)
    try:
        renderer.render_rows(mj.render_state(), egl)
    finally:
        renderer.close()
    ray = pixels.permute(0, 2, 3, 1).numpy()
    mse = ((ray.astype(float) - egl.astype(float)) ** 2).mean(axis=(1, 2, 3))
    assert (10 * np.log10(255**2 / mse) > MIN_PSNR_DB).all()
    ray_mask, egl_mask = goal_mask(ray), goal_mask(egl)
    assert egl_mask.sum(axis=(1, 2)).min() > 0.05 * FRAME_SIZE**2  # the goal is in view in every world
    iou = (ray_mask & egl_mask).sum(axis=(1, 2)) / (ray_mask | egl_mask).sum(axis=(1, 2))
    assert (iou > MIN_MASK_IOU).all(), iou


# --- the TorchRL env on the warp backend --------------------------------------------------------------------------
ENV_STEPS, EPISODE_STEPS = 20, 8  # two episode ends, so the collector's partial resets are crossed
REACH_STEPS = 80  # the scripted reaches hold their goal in every env by step 65 on MuJoCo (the others: SOLVE_STEPS)
OBS_ATOL = 1e-4  # proprio and oracle state; measured worst 5e-6, reward 1e-6 (float32 against float64, 20 steps)


def warp_env(name: str, num_envs: int, **kwargs):
    return make_env(name, num_envs, backend=WarpBackend(), seed=0, **kwargs)


def test_the_env_on_warp_follows_the_env_on_mujoco():
    mj = make_env("franka_reach", NUM_WORLDS, 32, seed=0, episode_length=EPISODE_STEPS)
    warp = warp_env("franka_reach", NUM_WORLDS, image_size=32, episode_length=EPISODE_STEPS)
    generator = torch.Generator().manual_seed(0)
    td_mj, td_warp = mj.reset(), warp.reset()
    ends = 0
    for _ in range(ENV_STEPS):
        action = 2 * torch.rand(NUM_WORLDS, mj.action_spec.shape[-1], generator=generator) - 1
        td_mj, next_mj = mj.step_and_maybe_reset(td_mj.set("action", action))
        td_warp, next_warp = warp.step_and_maybe_reset(td_warp.set("action", action))
        got, want = td_warp["next"], td_mj["next"]
        for key, atol in (("proprio", OBS_ATOL), ("state", OBS_ATOL), ("reward", REWARD_ATOL)):
            assert got[key].device == warp.device and got[key].dtype == torch.float32
            torch.testing.assert_close(got[key], want[key], atol=atol, rtol=0)
        for key in ("done", "terminated", "truncated", "success", "unstable"):
            assert torch.equal(got[key], want[key]), key
        assert got["pixels"].shape == (NUM_WORLDS, 3, 32, 32) and got["pixels"].dtype == torch.uint8
        ends += int(got["done"].sum())
        td_mj, td_warp = next_mj, next_warp
    assert ends == 2 * NUM_WORLDS


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(TASKS))
def test_the_scripted_controller_succeeds_on_warp(name):
    """Each task's controller (the reach, the Franka gripper's and the Allegro hand's grasps, the drawer pull) meets
    the MuJoCo backend's solvability bar on warp within its solvability tests' steps (80 for the reaches); the
    kernels the sim comparison compiled for these models are reused."""
    env = warp_env(name, 4, pixels=False)
    success = run_scripted_episode(env, max_steps=REACH_STEPS if name.endswith("reach") else SOLVE_STEPS)
    assert success.mean() >= MIN_SUCCESS, f"{name}: scripted success {success.tolist()}"


def test_a_pixel_run_trains_on_warp(tmp_path, tiny_reach_run):
    overrides = [*tiny_reach_run, "method=mvp", "scale.iterations=2", "sim.backend=warp", "logger=none"]
    with initialize_config_dir(str(config_dir()), version_base=None):
        rows = train(validate_config(compose("config", overrides=overrides)), tmp_path)
    assert [row["frames"] for row in rows] == [16, 32]  # 2 envs x 8 steps, twice


# --- the test-time shifts, drawn by the ray tracer ----------------------------------------------------------------
def reset_frames(**shift) -> torch.Tensor:
    """(N, 3, H, W) float frames of the first reset of FrankaReach on warp with ``shift``."""
    return warp_env("franka_reach", 2, image_size=FRAME_SIZE, **shift).reset()["pixels"].float()


@pytest.fixture(scope="module")
def plain():
    return reset_frames()


def tint(frames: torch.Tensor, more: int, less: int) -> float:
    """How much channel ``more`` exceeds channel ``less`` on average (0 R, 1 G, 2 B)."""
    return (frames[:, more] - frames[:, less]).mean().item()


def test_lighting_dims_and_brightens_the_frame(plain):
    assert reset_frames(lighting="dim").mean() < 0.7 * plain.mean() < 0.7 * reset_frames(lighting="bright").mean()
    assert (reset_frames(lighting="side") - plain).abs().mean() > 5  # the sun turned


@pytest.mark.parametrize(
    ("shift", "more", "less"),
    [({"background": "blue"}, 2, 0), ({"table_color": "red"}, 0, 2), ({"table_color": "blue"}, 2, 0)],
)
def test_background_and_table_colours_tint_the_frame(plain, shift, more, less):
    assert tint(reset_frames(**shift), more, less) > tint(plain, more, less) + 10


@pytest.mark.parametrize("shift", [{"table_texture": "checker"}, {"camera_jitter": "large"}])
def test_a_texture_or_a_moved_camera_changes_the_frame(plain, shift):
    assert (reset_frames(**shift) - plain).abs().mean() > 2


@pytest.mark.parametrize(("shift", "more", "less"), [({"goal_color": "blue"}, 2, 1), ({"distractor": "sphere"}, 0, 1)])
def test_a_recoloured_goal_or_a_distractor_is_drawn_in_its_colour(plain, shift, more, less):
    """The pixels that change are of the new colour: the blue goal's (plain: green), the red distractor's."""
    frames = reset_frames(**shift)
    changed = (frames - plain).abs().amax(dim=1) > 40  # (N, H, W)
    assert changed.sum() >= 10
    colour = frames.permute(0, 2, 3, 1)[changed]  # (K, 3)
    assert (colour[:, more] - colour[:, less]).mean() > 30
