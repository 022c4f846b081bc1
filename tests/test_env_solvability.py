"""Each task can be solved: the scripted controller (privileged oracle state) meets the success rule.

The solvability runs are slow-marked (a few seconds each; 8 envs per task, 300 of the episode's steps); the
IK building blocks and the objects' grasp parts are checked directly.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest
from scripted_episode import run_scripted_episode

from ttt_mc.envs import constants as C
from ttt_mc.envs import make_env
from ttt_mc.envs.assets import kuka
from ttt_mc.envs.assets.objects import grasp_part
from ttt_mc.envs.scripted import AllegroGrasp, DifferentialIK, ScriptedController

MIN_SUCCESS = 7 / 8  # the controller is reliable, not perfect: one slip in eight envs is tolerated
SOLVE_STEPS = 300  # of the 500-step episodes: every env succeeds by step 224-281 (seed 0, 4 envs; reach by 65)


@pytest.mark.slow
@pytest.mark.parametrize(
    "name", ["franka_reach", "franka_pick", "franka_move", "franka_cabinet", "kuka_pick", "kuka_move", "kuka_cabinet"]
)
def test_scripted_controller_solves(name: str) -> None:
    env = make_env(name, 8, pixels=False, seed=0)
    success = run_scripted_episode(env, max_steps=SOLVE_STEPS)
    assert success.mean() >= MIN_SUCCESS, f"{name}: scripted success {success.tolist()}"


@pytest.mark.slow
@pytest.mark.parametrize(
    ("name", "obj"), [(name, obj) for name in ("franka_pick", "kuka_pick") for obj in ("box", "can", "mug", "banana")]
)
def test_scripted_controller_grasps_test_time_objects(name: str, obj: str) -> None:
    env = make_env(name, 8, pixels=False, seed=0, object=obj)
    success = run_scripted_episode(env, max_steps=SOLVE_STEPS)
    assert success.mean() >= MIN_SUCCESS, f"{name} with a {obj}: scripted success {success.tolist()}"


@pytest.mark.parametrize(("obj", "hooked"), [(None, False), ("can", False), ("banana", True)])
def test_allegro_hooks_only_objects_too_low_for_its_finger_wall(obj, hooked) -> None:
    """The 3.6 cm banana is hooked (walled fingertips would reach the table first): the pinch site goes to its
    bottom, beyond it along the fingers (world -x across its middle capsule). The 6 cm cube and the can are not."""
    env = make_env("kuka_pick", 1, pixels=False, **({"object": obj} if obj else {}))
    policy = ScriptedController(env).policies[0]
    assert policy.hand.hook is hooked
    if hooked:
        part = grasp_part(env.model, "object")
        np.testing.assert_allclose(policy.offset, part.centre + (-C.KUKA_HOOK_SETBACK, 0.0, -part.top), atol=1e-9)


@pytest.mark.parametrize(
    ("obj", "centre", "axes"),
    [
        (None, (0.0, 0.0, 0.0), [(1, 0, 0), (0, 1, 0)]),  # a cube closes across either pair of faces
        ("box", (0.0, 0.0, 0.0), [(1, 0, 0)]),  # across its thin side (6 cm), never its 16 cm width
        ("mug", (0.0, 0.0, 0.0), [(1, 0, 0)]),  # the cylinder, fingers clear of the handle on +y
        ("banana", (0.0154, 0.0, 0.0), [(1, 0, 0)]),  # the middle capsule, off the bounding-box centre
    ],
)
def test_grasp_part_comes_from_the_object_geometry(obj, centre, axes) -> None:
    env = make_env("franka_pick", 1, pixels=False, **({"object": obj} if obj else {}))
    part = grasp_part(env.model, "object")
    np.testing.assert_allclose(part.centre, centre, atol=1e-3)
    np.testing.assert_allclose(np.abs(part.closing_axes), axes, atol=1e-9)


def test_allegro_closed_fingers_stop_short_of_the_object() -> None:
    """At the closed finger targets the fingertips lie the object's half width plus a gap beyond the pinch
    site (so the thumb alone squeezes, see AllegroGrasp); the thumb target is its squeeze pose."""
    env = make_env("kuka_pick", 1, pixels=False)
    model, robot = env.model, env.robot
    for half_width in (0.018, 0.037):
        hand = AllegroGrasp(model, robot, half_width)
        data = mujoco.MjData(model)
        q = np.clip(np.asarray(robot.default_qpos), robot.lower, robot.upper)
        q[7:] = hand.closed
        for joint, value in zip(robot.joint_names, q, strict=True):
            data.joint(joint).qpos[0] = value
        mujoco.mj_kinematics(model, data)
        tips = np.mean([data.site(t).xpos for t in robot.fingertip_sites[:3]], axis=0)
        fingers = data.body("allegro_mount").xmat.reshape(3, 3)[:, 2]
        beyond = (tips - data.site(kuka.GRASP_SITE).xpos) @ fingers
        assert abs(beyond - (half_width + C.KUKA_FINGER_WALL_GAP)) < 0.002
        np.testing.assert_allclose(hand.closed[12:], C.KUKA_SQUEEZE_THUMB)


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
