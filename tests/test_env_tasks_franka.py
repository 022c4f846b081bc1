"""Franka cabinet/pick/move tasks, and the cabinet asset they use."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from ttt_mc.envs.assets import cabinet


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


def test_props_have_the_spec_mass_and_rest_in_the_drawer(cabinet_model: mujoco.MjModel) -> None:
    data = mujoco.MjData(cabinet_model)
    idx = cabinet.CabinetIndices.from_model(cabinet_model)
    pos = np.array([0.1, -0.05, 0.42])
    cabinet.reset_cabinet(data, idx, pos)
    for _ in range(120):
        mujoco.mj_step(cabinet_model, data)
    for name, expected in zip(cabinet.NAMES.props, cabinet.prop_positions(pos), strict=True):
        assert cabinet_model.body(name).mass[0] == pytest.approx(0.08**3 * 400)
        np.testing.assert_allclose(data.body(name).xpos, expected, atol=2e-3)


def test_pulling_the_handle_opens_the_drawer_up_to_its_limit(cabinet_model: mujoco.MjModel) -> None:
    data = mujoco.MjData(cabinet_model)
    idx = cabinet.CabinetIndices.from_model(cabinet_model)
    cabinet.reset_cabinet(data, idx, np.asarray(cabinet.CABINET_POS))
    drawer = cabinet_model.body(cabinet.NAMES.drawer).id
    for _ in range(600):
        data.xfrc_applied[drawer, 0] = 60.0  # pull towards the robot (+x)
        mujoco.mj_step(cabinet_model, data)
    assert cabinet.drawer_opening(data, idx) == pytest.approx(0.4, abs=5e-3)
    lo, hi = _body_aabb(cabinet_model, data, cabinet.NAMES.props[0])
    assert hi[2] > cabinet.CABINET_POS[2] + cabinet.DRAWER_POS[2]  # the props rode along, still in the drawer


def test_reset_moves_the_cabinet_and_closes_the_drawer(cabinet_model: mujoco.MjModel) -> None:
    data = mujoco.MjData(cabinet_model)
    idx = cabinet.CabinetIndices.from_model(cabinet_model)
    data.qpos[idx.drawer_qpos] = 0.3
    offset = np.array([0.07, -0.03, 0.04])
    cabinet.reset_cabinet(data, idx, np.asarray(cabinet.CABINET_POS) + offset)
    mujoco.mj_forward(cabinet_model, data)
    assert cabinet.drawer_opening(data, idx) == 0.0
    np.testing.assert_allclose(
        data.site(cabinet.NAMES.handle_site).xpos, np.array([0.4065, 0, 0.7772]) + offset
    )


def test_sampled_cabinet_positions_stay_in_the_spec_range() -> None:
    rng = np.random.default_rng(0)
    pos = np.stack([cabinet.sample_cabinet_pos(rng) for _ in range(500)])
    assert np.all(np.abs(pos - cabinet.CABINET_POS) <= cabinet.CABINET_POS_DELTA)
    assert np.all(pos.std(0) > 0.02)
