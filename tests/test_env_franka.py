"""The Franka MJCF: forward kinematics against the spec's checkpoints, and what the wrist camera sees."""

import mujoco
import numpy as np
import pytest

from ttt_mc.envs import constants as C
from ttt_mc.envs.assets.franka import DEFAULT_QPOS
from ttt_mc.envs.pixmc_env import build_model
from ttt_mc.envs.render import FrameRenderer
from ttt_mc.envs.tasks import TASKS

FK_TOLERANCE_M = 1e-3  # the spec rounds to 1 mm


@pytest.fixture(scope="module")
def franka():
    model, robot = build_model(TASKS["franka_reach"])
    data = mujoco.MjData(model)
    data.qpos[[model.joint(j).qposadr[0] for j in robot.joint_names]] = DEFAULT_QPOS
    mujoco.mj_forward(model, data)
    return model, robot, data


@pytest.mark.parametrize(
    ("point", "expected"),
    [
        ("hand", (0.784, 0.014, 0.800)),
        ("grasp_midpoint", (0.739, 0.107, 0.789)),
        ("left_grasp", (0.739, 0.111, 0.824)),
        ("right_grasp", (0.738, 0.102, 0.755)),
        ("camera", (0.728, 0.037, 0.799)),
    ],
)
def test_default_pose_matches_spec_fk(franka, point, expected):
    model, robot, data = franka
    positions = {
        "hand": data.body("panda_hand").xpos,
        "left_grasp": data.site("left_grasp").xpos,
        "right_grasp": data.site("right_grasp").xpos,
        "grasp_midpoint": 0.5 * (data.site("left_grasp").xpos + data.site("right_grasp").xpos),
        "camera": data.cam(robot.camera).xpos,
    }
    np.testing.assert_allclose(positions[point], expected, atol=FK_TOLERANCE_M)


def test_zero_pose_hand_position(franka):
    model, robot, _ = franka
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    # docs/pixmc_spec.md §8: q = 0 puts the hand at (0.088, 0, 0.926) in the base frame (at x = 1, turned 180 deg)
    np.testing.assert_allclose(data.body("panda_hand").xpos, (1 - 0.088, 0.0, 0.926), atol=1e-6)


def test_robot_description_is_pixmc_order(franka):
    model, robot, _ = franka
    assert robot.joint_names[:7] == tuple(f"panda_joint{i}" for i in range(1, 8))
    assert robot.num_dofs == 9 and robot.speed_scale[7:] == (0.1, 0.1)
    for joint, lo, hi in zip(robot.joint_names, robot.lower, robot.upper, strict=True):
        np.testing.assert_allclose(model.joint(joint).range, (lo, hi))
    assert model.opt.timestep == pytest.approx(C.PHYSICS_DT)


def test_wrist_camera_sees_fingers_and_hand_band(franka):
    """Segmentation at 224 px: the hand housing fills the bottom rows; pads sit as in the references."""
    model, robot, data = franka
    size = 224
    renderer = mujoco.Renderer(model, size, size)
    renderer.enable_segmentation_rendering()
    renderer.update_scene(data, camera=robot.camera)
    seg = renderer.render()[..., 0]
    renderer.close()
    body_of = np.where(seg >= 0, model.geom_bodyid[np.clip(seg, 0, None)], -1)
    hand = model.body("panda_hand").id
    assert (body_of[-4:] == hand).mean() > 0.95  # the full-width light band (reference rows 216-223)
    pad_geoms = [g for g in range(model.ngeom) if model.geom_rgba[g][0] < 0.1 and model.geom_bodyid[g] != 0]
    pad_rows = np.flatnonzero(np.isin(seg, pad_geoms).any(axis=1))
    # reference pads span rows 154-196 (the reference wrist frames, docs/pixmc_spec.md §1.6)
    assert abs(pad_rows.min() - 154) <= 3 and abs(pad_rows.max() - 196) <= 3


def test_wrist_image_bottom_is_gripper_colours(franka):
    model, robot, data = franka
    frames = FrameRenderer(model, robot.camera, 64)
    row = np.concatenate([data.qpos, data.mocap_pos.ravel(), data.mocap_quat.ravel()])
    out = np.empty((1, 64, 64, 3), np.uint8)
    frames.render_rows(row[None], out)
    frames.close()
    bottom = out[0, 40:60].astype(int).mean(axis=2)
    assert (bottom < 70).mean() > 0.15  # dark fingers/pads in the lower part of the view
