"""The Kuka iiwa7 + Allegro robot (envs/assets/kuka.py) and the Kuka PixMC tasks."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
import torch

from ttt_mc.envs import constants as C
from ttt_mc.envs.assets import cabinet, kuka, objects
from ttt_mc.envs.assets.scene import add_table, compile_scene, new_scene


def _build(self_collision: bool = False) -> tuple[mujoco.MjModel, kuka.RobotDescription]:
    spec = new_scene("kuka_test")
    add_table(spec)
    robot = kuka.add_kuka(spec, self_collision=self_collision)
    return compile_scene(spec), robot


@pytest.fixture(scope="module")
def built():
    return _build()


def _at_pose(model: mujoco.MjModel, robot, q: np.ndarray) -> mujoco.MjData:
    data = mujoco.MjData(model)
    for name, value in zip(robot.joint_names, q, strict=True):
        data.joint(name).qpos[0] = value
        data.actuator(f"act_{name}").ctrl[0] = value
    mujoco.mj_forward(model, data)
    return data


def _default_q(robot) -> np.ndarray:
    return np.clip(robot.default_qpos, robot.lower, robot.upper)


def test_dofs_actuators_and_order(built):
    model, robot = built
    assert model.nq == model.nv == model.nu == 23 == robot.num_dofs
    qadr = [model.joint(j).qposadr[0] for j in robot.joint_names]
    assert qadr == sorted(qadr), "DOF order must be PixMC's: arm 1..7, index, middle, ring, thumb"
    assert robot.joint_names[7:11] == tuple(f"index_joint_{i}" for i in range(4))
    assert robot.joint_names[-1] == "thumb_joint_3"
    for joint, act in zip(robot.joint_names, robot.actuator_names, strict=True):
        assert model.actuator(act).trnid[0] == model.joint(joint).id


def test_limits_match_spec_table(built):
    model, robot = built
    jr = np.array([model.joint(j).range for j in robot.joint_names])
    cr = np.array([model.actuator(a).ctrlrange for a in robot.actuator_names])
    np.testing.assert_allclose(jr, np.c_[robot.lower, robot.upper], atol=1e-9)  # radians, not degrees
    np.testing.assert_allclose(cr, jr, atol=1e-9)
    np.testing.assert_allclose(jr[:7, 1], [2.967, 2.094, 2.967, 2.094, 2.967, 2.094, 3.054])
    np.testing.assert_allclose(jr[7:11], [[-0.558, 0.558], *[[-0.279, 1.728]] * 3])
    np.testing.assert_allclose(jr[19:], [[0.279, 1.571], [-0.332, 1.152], [-0.279, 1.728], [-0.279, 1.763]])


def test_ranges_are_radians_in_a_degree_spec_too():
    """A bare MjSpec compiles angles in degrees; the builder must convert, not reinterpret, its ranges."""
    spec = mujoco.MjSpec()
    assert spec.compiler.degree
    kuka.add_kuka(spec)
    model = spec.compile()
    np.testing.assert_allclose(model.joint("iiwa7_joint_2").range, [-2.094, 2.094])
    np.testing.assert_allclose(model.actuator("act_iiwa7_joint_2").ctrlrange, [-2.094, 2.094])


def test_drive_gains_and_efforts(built):
    model, robot = built
    kp = model.actuator_gainprm[:, 0]
    kv = -model.actuator_biasprm[:, 2]
    np.testing.assert_allclose(kp[:7], 400.0)
    np.testing.assert_allclose(kv[:7], 80.0)
    np.testing.assert_allclose(model.actuator_forcerange[:7, 1], [320, 320, 176, 176, 110, 40, 40])
    np.testing.assert_allclose(model.actuator_forcerange[7:, 1], 0.7)
    np.testing.assert_allclose(kp[7:11], [600, 600, 600, 1000])
    np.testing.assert_allclose(kv[19:], [30, 20, 20, 15])


def test_forward_kinematics_matches_spec_checkpoints(built):
    """docs/pixmc_spec.md §8 (scaled FK of the URDF, thumb_joint_0 clamped to 0.279)."""
    model, robot = built
    data = _at_pose(model, robot, _default_q(robot))
    np.testing.assert_allclose(data.body("allegro_mount").xpos, [0.800, 0.0, 0.931], atol=2e-3)
    np.testing.assert_allclose(data.site("index_tip").xpos, [0.554, -0.025, 0.916], atol=2e-3)
    np.testing.assert_allclose(data.site("thumb_tip").xpos, [0.764, -0.138, 0.901], atol=2e-3)
    mount_z = data.body("allegro_mount").xmat.reshape(3, 3)[:, 2]
    assert mount_z[0] < -0.99, "the mount (and camera) should look along world -x, towards the table"


def test_robot_links_are_gravity_free_and_scaled(built):
    model, robot = built
    assert all(model.body_gravcomp[model.body(link.name).id] == 1.0 for link in kuka.kuka_links())
    link3 = model.body("iiwa7_link_3")
    np.testing.assert_allclose(link3.pos, [0, 0.9 * 0.21, 0], atol=1e-9)
    np.testing.assert_allclose(link3.mass, 4.05623 * 0.9**3)


def test_holds_default_pose_for_two_seconds(built):
    model, robot = built
    q0 = _default_q(robot)
    data = _at_pose(model, robot, q0)
    qadr = [model.joint(j).qposadr[0] for j in robot.joint_names]
    mujoco.mj_step(model, data, nstep=int(2.0 / model.opt.timestep))
    assert np.abs(data.qpos[qadr] - q0).max() < 1e-3
    assert np.abs(data.qvel).max() < 1e-2
    assert data.ncon == 0


@pytest.mark.parametrize(("joint", "t90_max"), [("index_joint_1", 0.2), ("thumb_joint_0", 0.2), ("iiwa7_joint_7", 0.6)])
def test_drive_tracks_a_step_without_overshoot(built, joint, t90_max):
    """A 0.5 rad target step: reached (90%) in time, little overshoot, settled after 1 s (no chatter)."""
    model, robot = built
    q0 = _default_q(robot)
    data = _at_pose(model, robot, q0)
    k = robot.joint_names.index(joint)
    data.actuator(f"act_{joint}").ctrl[0] = q0[k] + 0.5
    traj = []
    for _ in range(240):
        mujoco.mj_step(model, data)
        traj.append(data.joint(joint).qpos[0] - q0[k])
    traj = np.array(traj)
    t90 = np.argmax(traj > 0.45) * model.opt.timestep
    assert 0 < t90 <= t90_max
    assert traj.max() < 0.5 + 0.02
    assert abs(traj[-1] - 0.5) < 0.01


@pytest.mark.parametrize("self_collision", [False, True])
def test_no_contacts_in_reset_poses(self_collision):
    model, robot = _build(self_collision)
    rng = np.random.default_rng(0)
    for _ in range(20):
        q = np.clip(robot.default_qpos + rng.uniform(-C.RESET_NOISE, C.RESET_NOISE, 23), robot.lower, robot.upper)
        data = _at_pose(model, robot, q)
        assert data.ncon == 0, [(model.geom(c.geom1).name, model.geom(c.geom2).name) for c in data.contact]


def test_self_collision_option_switches_robot_robot_contacts():
    def robot_pair_collides(model) -> bool:
        g1, g2 = model.body("iiwa7_link_2").geomadr[0], model.body("iiwa7_link_5").geomadr[0]
        t, a = model.geom_contype, model.geom_conaffinity
        return bool((t[g1] & a[g2]) or (t[g2] & a[g1]))

    assert not robot_pair_collides(_build(False)[0])
    assert robot_pair_collides(_build(True)[0])


def test_fingertip_sites_sit_at_spec_offsets(built):
    model, robot = built
    assert robot.fingertip_sites == ("index_tip", "middle_tip", "ring_tip", "thumb_tip")
    for site, finger in zip(robot.fingertip_sites, kuka.FINGERS, strict=True):
        s = model.site(site)
        assert model.body(s.bodyid[0]).name == f"{finger}_link_3"
        # world units, not scaled (docs/pixmc_spec.md §1.7)
        expected = (0.06 if finger == "thumb" else 0.045, 0.01, 0.0)
        np.testing.assert_allclose(s.pos, expected)


def test_wrist_camera_sees_the_hand_at_the_top(built):
    model, robot = built
    data = _at_pose(model, robot, _default_q(robot))
    size = 64
    with mujoco.Renderer(model, size, size) as renderer:
        renderer.enable_segmentation_rendering()
        renderer.update_scene(data, camera=robot.camera)
        seg = renderer.render()[..., 0]
    hand_first = model.body("allegro_mount").id
    body = np.where(seg >= 0, model.geom_bodyid[np.maximum(seg, 0)], -1)
    hand = body >= hand_first
    assert hand[: size // 8].mean() > 0.5, "the top rows should mostly show the hand"
    assert not hand[-size // 4 :].any(), "the bottom rows should show the scene, not the hand"
    tips = np.isin(body, [model.body(f"{f}_link_3").id for f in kuka.FINGERS[:3]])
    rows = np.flatnonzero(tips.any(axis=1))
    assert rows.size and size * 0.3 < rows.mean() < size * 0.5, "fingertips near row 93/224 as in kuka_ego_*.png"


def test_adding_a_second_kuka_is_refused():
    spec = new_scene("kuka_twice")
    kuka.add_kuka(spec)
    with pytest.raises(ValueError, match="already has a Kuka"):
        kuka.add_kuka(spec)


# --- Kuka tasks ---------------------------------------------------------------------------------------------
def _kuka_env(name: str, num_envs: int = 2, **kwargs):
    from ttt_mc.envs import make_env

    return make_env(name, num_envs=num_envs, pixels=False, seed=0, **kwargs)


def _oracle(env) -> np.ndarray:
    """The oracle state of the current (constructed) sim state: proprio prefix + the task's features."""
    return np.concatenate([env.proprio(), env.task.task_state(env.sim)], axis=1)


def _place(env, q: np.ndarray | None = None) -> np.ndarray:
    """Put every env's robot at ``q`` (default pose if None) at rest; returns the (N, 23) pose."""
    ids = np.arange(env.num_envs)
    q = np.tile(_default_q(env.robot), (env.num_envs, 1)) if q is None else q
    env.sim.set_robot_state(ids, q)
    env.sim.forward(ids)
    return q


@pytest.mark.parametrize("name", ["kuka_reach", "kuka_cabinet", "kuka_pick", "kuka_move"])
def test_kuka_env_specs(name):
    from torchrl.envs.utils import check_env_specs

    from ttt_mc.envs import make_env

    env = make_env(name, num_envs=2, image_size=16, seed=0)
    check_env_specs(env)
    td = env.reset()
    assert td["proprio"].shape == (2, 46) and env.action_spec.shape == (2, 23)
    assert td["pixels"].shape == (2, 3, 16, 16)
    assert td["state"].shape == (
        2,
        {"kuka_reach": 55, "kuka_cabinet": 77, "kuka_pick": 77, "kuka_move": 82}[name],
    )
    assert env.episode_length == (200 if name == "kuka_reach" else 500)
    assert not env.sim.arm_contact().any(), "reset poses touch nothing"
    env.close()


def test_kuka_reach_oracle_layout_and_reward_by_hand():
    env = _kuka_env("kuka_reach")
    env.reset()
    _place(env)
    index = env.sim.site_pos("index_tip").copy()
    goal = index + np.array([[0.03, 0.0, 0.0], [0.0, 0.1, 0.0]])  # inside / outside the bonus radius
    env.sim.set_mocap_pos("goal", np.arange(2), goal)
    env.sim.forward(np.arange(2))
    state = _oracle(env)
    assert state.shape == (2, 55)
    np.testing.assert_allclose(state[:, 46:49], index, atol=1e-6)
    np.testing.assert_allclose(state[:, 49:52], goal, atol=1e-6)
    np.testing.assert_allclose(state[:, 52:55], goal - index, atol=1e-6)
    action = np.full((2, 23), 0.5)
    d = np.array([0.03, 0.1])
    expected = 0.08 / (0.04 + d) + 0.4 * 0.5 * (d <= 0.04) - 0.01 * 23 * 0.25
    np.testing.assert_allclose(env.task.reward(env.sim, action), expected, rtol=1e-9)
    np.testing.assert_array_equal(env.task.success(env.sim), [True, False])
    env.close()


def test_kuka_reach_goal_reset_range():
    env = _kuka_env("kuka_reach", num_envs=64)
    env.reset()
    goal = env.sim.mocap_pos("goal")
    lo, hi = np.array([0.25, -0.3, 0.45]), np.array([0.65, 0.3, 0.85])
    assert (goal >= lo).all() and (goal <= hi).all()
    assert (goal.min(0) < lo + 0.05).all() and (goal.max(0) > hi - 0.05).all()
    env.close()


def test_kuka_reach_terminates_on_arm_contact_and_times_out():
    env = _kuka_env("kuka_reach", episode_length=200)
    td = env.reset()
    q = _place(env)
    q[0, 1], q[0, 3] = 2.094, 0.0  # env 0: shoulder folded forward, arm straight: link_6/7 hit the table
    _place(env, q)
    td["action"] = torch.zeros(2, 23)
    out = env.step(td)["next"]
    assert out["terminated"].ravel().tolist() == [True, False]
    env.reset()
    for _ in range(200):
        td["action"] = torch.zeros(2, 23)
        out = env.step(td)["next"]
    assert out["truncated"].all() and not out["terminated"].any()
    env.close()


@pytest.mark.slow
def test_scripted_ik_solves_kuka_reach():
    """The tasks' damped-least-squares reach policy, on the index fingertip, from the oracle state."""
    from ttt_mc.envs.scripted import ReachPolicy

    env = _kuka_env("kuka_reach", num_envs=8)
    td = env.reset()
    # oracle layout: proprio(46), index(3), goal(3), goal - index(3)
    assert env.state_layout["goal_pos"] == slice(49, 52)
    policies = [ReachPolicy(env.model, env.robot, env.state_layout, sites=["index_tip"]) for _ in range(env.num_envs)]
    for _ in range(120):
        state = td["state"].numpy()
        actions = np.stack([p(s) for p, s in zip(policies, state, strict=True)])
        td["action"] = torch.as_tensor(actions, dtype=torch.float32)
        td = env.step(td)["next"]
        assert not td["terminated"].any()
    assert td["success"].all()
    env.close()


def _set_cube(env, pos: np.ndarray) -> None:
    ids = np.arange(env.num_envs)
    env.sim.set_joint_qpos("object_joint", ids, objects.free_pose(pos))
    env.sim.forward(ids)


def _tips(env) -> list[np.ndarray]:
    return [env.sim.site_pos(s).copy() for s in ("index_tip", "middle_tip", "ring_tip", "thumb_tip")]


def _tip_terms(point: np.ndarray, tips: list[np.ndarray], dist_min: float) -> np.ndarray:
    inv = [1.0 / (0.04 + np.maximum(np.linalg.norm(point - t, axis=1), dist_min)) for t in tips]
    return 0.04 * (inv[0] + inv[1] + inv[2]) + 0.08 * inv[3]


@pytest.mark.parametrize("name", ["kuka_pick", "kuka_move"])
def test_kuka_pick_move_oracle_and_reward_by_hand(name):
    env = _kuka_env(name)
    env.reset()
    _place(env)
    cube = np.array([[0.55, 0.05, 0.80], [0.45, -0.1, 0.43]])  # env 0 lifted at the pick goal, env 1 resting
    _set_cube(env, cube)
    goal = np.array([[0.55, 0.05, 0.75], [0.6, 0.1, 0.7]])
    if name == "kuka_move":
        env.sim.set_mocap_pos("goal", np.arange(2), goal)
        env.sim.forward(np.arange(2))
    tips, cube = _tips(env), env.sim.body_pos("object").copy()
    state = _oracle(env)
    palm = cube if name == "kuka_pick" else goal  # PixMC's "palm" slot bug
    np.testing.assert_allclose(state[:, 46:49], palm, atol=1e-6)
    np.testing.assert_allclose(state[:, 49:61], np.concatenate(tips, axis=1), atol=1e-6)
    np.testing.assert_allclose(state[:, 61:64], cube, atol=1e-6)
    if name == "kuka_pick":
        np.testing.assert_allclose(state[:, 64:76], np.concatenate([cube - t for t in tips], 1), atol=1e-6)
        np.testing.assert_allclose(state[:, 76], 0.8 - cube[:, 2], atol=1e-6)
        og_d = np.abs(0.8 - cube[:, 2])
    else:
        np.testing.assert_allclose(state[:, 64:67], goal, atol=1e-6)
        np.testing.assert_allclose(state[:, 67:79], np.concatenate([cube - t for t in tips], 1), atol=1e-6)
        np.testing.assert_allclose(state[:, 79:82], goal - cube, atol=1e-6)
        og_d = np.linalg.norm(goal - cube, axis=1)
    above = (cube[:, 2] - 0.43 > 0.02).astype(float)
    action = np.full((2, 23), -0.2)
    expected = (
        _tip_terms(cube, tips, 0.03)
        + 4.0 * 0.5 * above
        + 1.28 * above / (0.04 + og_d)
        + 4.0 * 0.5 * (og_d <= 0.06)
        - 0.01 * 23 * 0.04
    )
    np.testing.assert_allclose(env.task.reward(env.sim, action), expected, rtol=1e-9)
    radius = 0.1 if name == "kuka_pick" else 0.0675
    np.testing.assert_array_equal(env.task.success(env.sim), og_d <= radius)
    assert env.task.success(env.sim).tolist() == [True, False]
    env.close()


def test_kuka_move_success_radius_and_hold_rule():
    """og_d = 0.065 is inside the success radius 0.0675 but outside the 0.06 bonus; success needs 10 steps."""
    env = _kuka_env("kuka_move", num_envs=1)
    td = env.reset()
    cube = env.sim.body_pos("object").copy()
    for step in range(1, 11):
        env.sim.set_mocap_pos("goal", np.arange(1), cube + [0.0, 0.0, 0.065])
        td["action"] = torch.zeros(1, 23)
        td = env.step(td)["next"]
        assert td["success"].item() == (step >= 10)
    assert env.task.reward_terms["height_bonus_reward"](env.sim, np.zeros((1, 23))).item() == 0.0
    env.close()


def test_kuka_pick_drop_termination_threshold():
    env = _kuka_env("kuka_pick")
    td = env.reset()
    _set_cube(env, np.array([[0.5, 0.0, 0.43 - 0.065], [0.5, 0.0, 0.43 - 0.055]]))
    np.testing.assert_array_equal(env.task.failure(env.sim), [True, False])
    _set_cube(env, np.array([[1.5, 0.0, 0.03], [0.5, 0.0, 0.43]]))  # env 0: on the floor beside the table
    td["action"] = torch.zeros(2, 23)
    out = env.step(td)["next"]
    assert out["terminated"].ravel().tolist() == [True, False]
    env.close()


def test_kuka_cabinet_oracle_reward_and_success_by_hand():
    env = _kuka_env("kuka_cabinet")
    env.reset()
    _place(env)
    ids = np.arange(2)
    env.sim.set_joint_qpos(cabinet.DRAWER_JOINT, ids, np.array([[0.33], [0.2]]))
    env.sim.forward(ids)
    tips, h = _tips(env), env.sim.site_pos(cabinet.NAMES.handle_site).copy()
    opening = np.array([0.33, 0.2])
    state = _oracle(env)
    closed_drawer = env.sim.body_pos(cabinet.NAMES.drawer) - opening[:, None] * [1.0, 0.0, 0.0]
    last_prop = closed_drawer + [cabinet.PROP_GRID_OFFSET, cabinet.PROP_GRID_OFFSET, 0.0]  # PixMC's last one
    np.testing.assert_allclose(state[:, 46:49], last_prop, atol=1e-6)  # the "palm" slot bug
    np.testing.assert_allclose(state[:, 49:61], np.concatenate(tips, axis=1), atol=1e-6)
    np.testing.assert_allclose(state[:, 61:64], h, atol=1e-6)
    np.testing.assert_allclose(state[:, 64:76], np.concatenate([h - t for t in tips], 1), atol=1e-6)
    np.testing.assert_allclose(state[:, 76], 0.4 - opening, atol=1e-6)
    expected = (
        _tip_terms(h, tips, 0.008)
        + 2.0 * 0.5 * (opening > 0.01)
        + 6.0 * opening
        + 2.0 * 0.5 * (opening >= 0.3)
        - 0.01 * 23 * 1.0
    )
    np.testing.assert_allclose(env.task.reward(env.sim, np.ones((2, 23))), expected, rtol=1e-9)
    assert min(np.linalg.norm(h - t, axis=1).min() for t in tips) > 0.1, "the hand is far from the handle"
    assert env.task.success(env.sim).tolist() == [True, False], "the hand need not be at the handle"
    env.close()


def test_kuka_pick_options_and_self_collision():
    env = _kuka_env("kuka_pick", object="can", distractor="color")
    assert env.model.body("distractor") is not None
    g = env.model.body("iiwa7_link_2").geomadr[0]
    assert env.model.geom_conaffinity[g] & env.model.geom_contype[g], "Kuka Pick/Move/Cabinet self-collide"
    env.close()
    reach = _kuka_env("kuka_reach")
    g = reach.model.body("iiwa7_link_2").geomadr[0]
    assert not reach.model.geom_conaffinity[g] & reach.model.geom_contype[g], "KukaReach does not"
    reach.close()


def test_thumb_swings_into_opposition_with_self_collision():
    """The thumb must reach its opposed pose (thumb_joint_0 = 1.5) past the palm and the mount: with our
    primitive palm it used to stall at ~0.4 rad against them, and no grasp could close."""
    model, robot = _build(self_collision=True)
    q = _default_q(robot)
    data = _at_pose(model, robot, q)
    data.actuator("act_thumb_joint_0").ctrl[0] = 1.5
    mujoco.mj_step(model, data, nstep=int(1.0 / model.opt.timestep))
    assert data.joint("thumb_joint_0").qpos[0] > 1.45
