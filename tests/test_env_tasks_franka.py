"""Franka cabinet/pick/move tasks, and the cabinet asset they use."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
import torch
from tensordict import TensorDict
from torchrl.envs.utils import check_env_specs

from ttt_mc.envs import PixMCEnv, make_env
from ttt_mc.envs.assets import cabinet, objects


@pytest.fixture(scope="module")
def cabinet_model() -> mujoco.MjModel:
    spec = mujoco.MjSpec()
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=(2, 2, 0.1))
    cabinet.add_cabinet(spec)
    return spec.compile()


def _body_aabb(model: mujoco.MjModel, data: mujoco.MjData, body: str) -> tuple[np.ndarray, np.ndarray]:
    """World bounding box of a body's own collision geoms (all cabinet geoms are axis-aligned boxes)."""
    ids = [g for g in range(model.ngeom) if model.geom_bodyid[g] == model.body(body).id and model.geom_contype[g]]
    lo = np.min([data.geom_xpos[g] - model.geom_size[g] for g in ids], axis=0)
    hi = np.max([data.geom_xpos[g] + model.geom_size[g] for g in ids], axis=0)
    return lo, hi


def test_cabinet_dimensions_match_the_sektion(cabinet_model: mujoco.MjModel) -> None:
    data = mujoco.MjData(cabinet_model)
    mujoco.mj_forward(cabinet_model, data)
    lo, hi = _body_aabb(cabinet_model, data, "cabinet")
    np.testing.assert_allclose(hi - lo, [0.63, 0.762, 0.764], atol=1e-3)
    assert hi[0] == pytest.approx(0.375, abs=1e-3)  # front face
    np.testing.assert_allclose(data.site(cabinet.NAMES.handle_site).xpos, [0.4065, 0, 0.7772], atol=1e-4)


def test_drawer_joint_parameters(cabinet_model: mujoco.MjModel) -> None:
    joint = cabinet_model.joint(cabinet.DRAWER_JOINT)
    assert joint.type[0] == mujoco.mjtJoint.mjJNT_SLIDE
    np.testing.assert_allclose(cabinet_model.jnt_axis[joint.id], [1, 0, 0])
    np.testing.assert_allclose(joint.range, [0, 0.4])
    assert cabinet_model.dof_damping[joint.dofadr[0]] == 10.0
    assert cabinet_model.dof_armature[joint.dofadr[0]] == 0.005
    np.testing.assert_allclose(cabinet_model.body(cabinet.NAMES.drawer).pos, [0.0515, 0, 0.3172])
    assert cabinet_model.nq == 1 + 7 * cabinet.NUM_PROPS  # only the top drawer moves


def _place_cabinet(model: mujoco.MjModel, data: mujoco.MjData, pos: np.ndarray) -> None:
    """What the task reset does: move the mocap root, close the drawer, put the props into it."""
    data.mocap_pos[model.body(cabinet.NAMES.body).mocapid[0]] = pos
    data.qpos[model.joint(cabinet.DRAWER_JOINT).qposadr[0]] = 0.0
    for name, prop_pos in zip(cabinet.NAMES.props, cabinet.prop_positions(pos), strict=True):
        adr = model.joint(f"{name}_joint").qposadr[0]
        data.qpos[adr : adr + 7] = objects.free_pose(prop_pos)
    mujoco.mj_forward(model, data)


def test_props_have_the_spec_mass_and_rest_in_the_drawer(cabinet_model: mujoco.MjModel) -> None:
    data = mujoco.MjData(cabinet_model)
    pos = np.array([0.1, -0.05, 0.42])
    _place_cabinet(cabinet_model, data, pos)
    for _ in range(120):
        mujoco.mj_step(cabinet_model, data)
    for name, expected in zip(cabinet.NAMES.props, cabinet.prop_positions(pos), strict=True):
        assert cabinet_model.body(name).mass[0] == pytest.approx(0.08**3 * 400)
        np.testing.assert_allclose(data.body(name).xpos, expected, atol=2e-3)


def test_pulling_the_handle_opens_the_drawer_up_to_its_limit(cabinet_model: mujoco.MjModel) -> None:
    data = mujoco.MjData(cabinet_model)
    _place_cabinet(cabinet_model, data, np.asarray(cabinet.CABINET_POS))
    drawer = cabinet_model.body(cabinet.NAMES.drawer).id
    for _ in range(600):
        data.xfrc_applied[drawer, 0] = 60.0  # pull towards the robot (+x)
        mujoco.mj_step(cabinet_model, data)
    assert data.joint(cabinet.DRAWER_JOINT).qpos[0] == pytest.approx(0.4, abs=5e-3)
    # the props rode along: still inside the drawer box (they may slide in it when it hits its stop)
    drawer_pos = data.body(cabinet.NAMES.drawer).xpos
    half = cabinet.PROP_EDGE / 2
    for name in cabinet.NAMES.props:
        rel = data.body(name).xpos - drawer_pos
        assert cabinet.DRAWER_X[0] + half < rel[0] < cabinet.DRAWER_X[1] - cabinet.FRONT - half + 1e-3
        assert rel[2] == pytest.approx(0.0, abs=2e-3)


def test_prop_positions_follow_the_cabinet() -> None:
    offsets = np.array([[0.07, -0.03, 0.04], [0.0, 0.0, 0.0]])
    pos = cabinet.prop_positions(np.asarray(cabinet.CABINET_POS) + offsets)
    assert pos.shape == (2, 4, 3)
    np.testing.assert_allclose(pos[0] - pos[1], np.broadcast_to(offsets[0], (4, 3)))
    np.testing.assert_allclose(np.abs(pos[1, :, :2] - pos[1, :, :2].mean(0)), cabinet.PROP_GRID_OFFSET)


# --- the three Franka task envs ---

TASK_STATE_DIMS = {"franka_cabinet": 34, "franka_pick": 34, "franka_move": 39}


def _env(name: str, n: int = 2, **options) -> PixMCEnv:
    return make_env(name, n, pixels=False, seed=0, **options)


@pytest.mark.parametrize("name", sorted(TASK_STATE_DIMS))
def test_specs_dims_and_episode_length(name: str) -> None:
    env = _env(name)
    check_env_specs(env)
    td = env.reset()
    assert td["state"].shape == (2, TASK_STATE_DIMS[name])
    np.testing.assert_allclose(td["state"].numpy(), _oracle(env), atol=1e-5)  # proprio + task features
    assert td["proprio"].shape == (2, 18) and env.action_spec.shape == (2, 9)
    assert env.episode_length == 500


def _settle(env: PixMCEnv) -> None:
    """Recompute kinematics after writing state directly (what reset does)."""
    env.sim.forward(np.arange(env.num_envs))


def _oracle(env: PixMCEnv) -> np.ndarray:
    """The oracle vector as the spec indexes it: proprio (18) then the task features."""
    return np.concatenate([env.proprio(), env.task.task_state(env.sim)], axis=1)


def _tips(env: PixMCEnv) -> tuple[np.ndarray, np.ndarray]:
    return env.sim.site_pos("left_grasp").copy(), env.sim.site_pos("right_grasp").copy()


def _place_object(env: PixMCEnv, pos) -> None:
    n = env.num_envs
    env.sim.set_joint_qpos("object_joint", np.arange(n), objects.free_pose(np.broadcast_to(pos, (n, 3))))
    _settle(env)


@pytest.mark.parametrize("name", ["franka_pick", "franka_move"])
def test_object_task_oracle_layout(name: str) -> None:
    env = _env(name)
    env.reset()
    _place_object(env, (0.55, -0.1, 0.5))
    state = _oracle(env)
    left, right = _tips(env)
    obj = np.array([0.55, -0.1, 0.5])
    np.testing.assert_allclose(state[:, 18:21], left, atol=1e-5)
    np.testing.assert_allclose(state[:, 21:24], right, atol=1e-5)
    np.testing.assert_allclose(state[:, 24:27], np.tile(obj, (2, 1)), atol=1e-5)
    if name == "franka_pick":
        np.testing.assert_allclose(state[:, 27:30], obj - left, atol=1e-5)
        np.testing.assert_allclose(state[:, 30:33], obj - right, atol=1e-5)
        np.testing.assert_allclose(state[:, 33], 0.8 - 0.5, atol=1e-6)
    else:
        goal = env.sim.mocap_pos("goal")
        np.testing.assert_allclose(state[:, 27:30], goal, atol=1e-5)
        np.testing.assert_allclose(state[:, 30:33], obj - left, atol=1e-5)
        np.testing.assert_allclose(state[:, 33:36], obj - right, atol=1e-5)
        np.testing.assert_allclose(state[:, 36:39], goal - obj, atol=1e-5)


def _finger_term(obj: np.ndarray, left: np.ndarray, right: np.ndarray) -> np.ndarray:
    """Hand computation of 0.08 * sum 1/(0.04 + max(d, 0.02)) over the two fingertips."""
    d = [max(np.linalg.norm(obj - t), 0.02) for t in (left, right)]
    return 0.08 * sum(1.0 / (0.04 + x) for x in d)


def test_pick_reward_and_success_on_constructed_states() -> None:
    env = _env("franka_pick", 1)
    env.reset()
    action = np.full((1, 9), 0.5)
    # resting on the table: only the fingertip term and the action penalty (9 * 0.25 * 0.01)
    _place_object(env, (0.5, 0.0, 0.4225))
    left, right = (t[0] for t in _tips(env))
    expected = _finger_term(np.array([0.5, 0, 0.4225]), left, right) - 0.0225
    assert env.task.reward(env.sim, action)[0] == pytest.approx(expected)
    assert not env.task.success(env.sim)[0]
    # held exactly at the goal height: lift 4*0.5, height distance 1.28/0.04, height bonus 4*0.5
    _place_object(env, (0.5, 0.0, 0.8))
    expected = _finger_term(np.array([0.5, 0, 0.8]), left, right) + 2.0 + 32.0 + 2.0 - 0.0225
    assert env.task.reward(env.sim, action)[0] == pytest.approx(expected)
    assert env.task.success(env.sim)[0]
    # 9 cm below the goal: still a success (tolerance 0.1) but no height bonus
    _place_object(env, (0.5, 0.0, 0.71))
    expected = _finger_term(np.array([0.5, 0, 0.71]), left, right) + 2.0 + 1.28 / 0.13 - 0.0225
    assert env.task.reward(env.sim, action)[0] == pytest.approx(expected)
    assert env.task.success(env.sim)[0]


def test_move_reward_and_single_step_success() -> None:
    env = _env("franka_move", 1)
    env.reset()
    goal = env.sim.mocap_pos("goal")[0].copy()
    _place_object(env, goal + (0.0, 0.0, 0.03))  # og_d = 0.03: bonus and success
    left, right = (t[0] for t in _tips(env))
    expected = _finger_term(goal + (0, 0, 0.03), left, right) + 2.0 + 1.28 / 0.07 + 2.0
    assert env.task.reward(env.sim, np.zeros((1, 9)))[0] == pytest.approx(expected)
    assert env.task.success(env.sim)[0]
    # one step inside the radius is enough, and the flag stays set after the object leaves (sticky)
    assert _step_zero(env)["success"][0]
    _place_object(env, goal + (0.0, 0.0, 0.2))
    assert not env.task.success(env.sim)[0] and _step_zero(env)["success"][0]


def test_pick_success_needs_ten_consecutive_steps() -> None:
    env = _env("franka_pick", 1)
    env.reset()
    flags = []
    for _ in range(10):
        _place_object(env, (0.5, 0.0, 0.8))  # held at the goal height (it falls ~1.4 mm per step)
        flags.append(bool(_step_zero(env)["success"][0]))
    assert flags == [False] * 9 + [True]


def test_cabinet_oracle_reward_and_success() -> None:
    env = _env("franka_cabinet", 1)
    env.reset()
    env.sim.set_joint_qpos(cabinet.DRAWER_JOINT, np.arange(1), np.array([[0.35]]))
    _settle(env)
    state = _oracle(env)[0]
    left, right = (t[0] for t in _tips(env))
    h = env.sim.site_pos(cabinet.NAMES.handle_site)[0]
    np.testing.assert_allclose(state[18:33], np.concatenate([left, right, h, h - left, h - right]), atol=1e-5)
    assert state[33] == pytest.approx(0.05, abs=1e-6)
    lfd, rfd = (max(np.linalg.norm(h - t), 0.008) for t in (left, right))
    assert min(lfd, rfd) > 0.04  # the default pose is far from the handle: leave = 1
    around = 0.5 * float((left[2] - h[2]) * (h[2] - right[2]) > 0)
    expected = 0.06 * (1 / (0.016 + lfd) + 1 / (0.016 + rfd)) + around + 1.0 + 6.0 * 0.35 + 0.0 + 1.0
    assert env.task.reward(env.sim, np.zeros((1, 9)))[0] == pytest.approx(expected)
    assert not env.task.success(env.sim)[0]  # open enough, but the hand is not at the handle


def _step_zero(env: PixMCEnv) -> TensorDict:
    """One env step with a zero action (the robot holds still); the "next" entries."""
    return env.step(TensorDict({"action": torch.zeros(env.num_envs, 9)}, [env.num_envs]))["next"]


def test_timeout_truncates_at_the_episode_length() -> None:
    env = _env("franka_pick", 1, episode_length=3)
    env.reset()
    flags = [bool(_step_zero(env)["truncated"][0]) for _ in range(3)]
    assert flags == [False, False, True]


def test_dropped_object_terminates() -> None:
    env = _env("franka_pick", 1)
    env.reset()
    _place_object(env, (0.1, 0.0, 0.3))  # off the table's edge, 12 cm below z0
    td = _step_zero(env)
    assert td["terminated"][0] and not td["truncated"][0]


@pytest.mark.parametrize("name", ["franka_pick", "franka_cabinet"])
def test_arm_contact_terminates(name: str) -> None:
    env = _env(name, 1)
    env.reset()
    assert not _step_zero(env)["terminated"][0]
    if name == "franka_pick":  # drop the cube onto the forearm
        _place_object(env, env.sim.body_pos("panda_link4")[0])
    else:  # slide the cabinet into the robot
        env.sim.set_mocap_pos(cabinet.NAMES.body, np.arange(1), np.array([[0.75, 0.0, 0.45]]))
        _settle(env)
    assert _step_zero(env)["terminated"][0]
