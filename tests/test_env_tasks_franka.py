"""Franka cabinet/pick/move tasks, and the cabinet asset they use."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from ttt_mc.envs.assets import cabinet, objects


@pytest.fixture(scope="module")
def cabinet_model() -> mujoco.MjModel:
    spec = mujoco.MjSpec()
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=(2, 2, 0.1))
    cabinet.add_cabinet(spec)
    return spec.compile()


def _body_aabb(model: mujoco.MjModel, data: mujoco.MjData, body: str) -> tuple[np.ndarray, np.ndarray]:
    """World bounding box of a body's own collision geoms (all cabinet geoms are axis-aligned boxes)."""
    ids = [
        g for g in range(model.ngeom) if model.geom_bodyid[g] == model.body(body).id and model.geom_contype[g]
    ]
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
