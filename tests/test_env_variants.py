"""Object assets (training cube, test-time objects, distractors) and, later, the Pick/Move variants."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from ttt_mc.envs.assets import objects


def _world_with(name: str, shape: objects.ObjectShape, pos=(0.0, 0.0, 0.0)) -> mujoco.MjSpec:
    spec = mujoco.MjSpec()
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=(1, 1, 0.1))
    objects.add_free_object(spec, name, shape, pos)
    return spec


ALL_SHAPES = [("target", k) for k in objects.OBJECT_KINDS] + [
    ("distractor", k) for k in objects.DISTRACTOR_KINDS
]


def _shape(role: str, kind: str, edge: float = objects.FRANKA_CUBE_EDGE) -> objects.ObjectShape:
    return objects.target_shape(kind, edge) if role == "target" else objects.distractor_shape(kind, edge)


@pytest.mark.parametrize(("edge", "mass"), [(0.045, 0.045**3 * 1000), (0.06, 0.06**3 * 1000)])
def test_cube_size_and_mass(edge: float, mass: float) -> None:
    model = _world_with("object", objects.target_shape(None, edge)).compile()
    np.testing.assert_allclose(model.geom("object_cube").size, [edge / 2] * 3)
    assert model.body("object").mass[0] == pytest.approx(mass)
    np.testing.assert_allclose(model.geom("object_cube").rgba, objects.CUBE_RGBA)


@pytest.mark.parametrize(
    ("kind", "mass"),
    [
        ("box", objects.BOX_MASS),
        ("can", objects.CAN_MASS),
        ("mug", objects.MUG_MASS),
        ("banana", objects.BANANA_MASS),
    ],
)
def test_test_time_object_masses(kind: str, mass: float) -> None:
    model = _world_with("object", objects.target_shape(kind, 0.045)).compile()
    assert model.body("object").mass[0] == pytest.approx(mass)


@pytest.mark.parametrize(("role", "kind"), ALL_SHAPES)
def test_objects_rest_at_half_height(role: str, kind: str) -> None:
    """Dropped from just above the floor, each object settles with its origin at ``half_height``."""
    shape = _shape(role, kind)
    model = _world_with("object", shape, (0, 0, shape.half_height + 0.002)).compile()
    data = mujoco.MjData(model)
    for _ in range(300):
        mujoco.mj_step(model, data)
    assert data.body("object").xpos[2] == pytest.approx(shape.half_height, abs=2e-3)


@pytest.mark.parametrize(("role", "kind"), ALL_SHAPES)
def test_footprint_radius_contains_the_object(role: str, kind: str) -> None:
    """Two objects whose footprint circles are 1 mm apart never touch, whatever the direction."""
    shape, cube = _shape(role, kind), objects.cube_shape(objects.FRANKA_CUBE_EDGE)
    spec = _world_with("a", shape, (0, 0, shape.half_height))
    objects.add_free_object(spec, "b", cube, (0, 0, cube.half_height))
    model = spec.compile()
    data = mujoco.MjData(model)
    b = model.joint("b_joint").qposadr[0]
    for angle in np.linspace(0, 2 * np.pi, 16, endpoint=False):
        data.qpos[b : b + 2] = (shape.radius + cube.radius + 1e-3) * np.array([np.cos(angle), np.sin(angle)])
        mujoco.mj_forward(model, data)
        bodies = {frozenset(model.geom_bodyid[[c.geom1, c.geom2]]) for c in data.contact[: data.ncon]}
        assert frozenset(model.body(n).id for n in ("a", "b")) not in bodies, f"touch at {angle:.2f} rad"


def test_distractors_differ_from_the_cube_in_one_attribute() -> None:
    edge = objects.FRANKA_CUBE_EDGE
    color = _world_with("d", objects.distractor_shape("color", edge)).compile().geom("d_cube")
    assert not np.allclose(color.rgba, objects.CUBE_RGBA) and np.allclose(color.size, edge / 2)
    shape = _world_with("d", objects.distractor_shape("shape", edge)).compile().geom("d_sphere")
    assert shape.size[0] == pytest.approx(edge / 2) and np.allclose(shape.rgba, objects.CUBE_RGBA)
    size = _world_with("d", objects.distractor_shape("size", edge)).compile().geom("d_cube")
    assert size.size[0] * 2 == pytest.approx(0.06) and np.allclose(size.rgba, objects.CUBE_RGBA)


def test_unknown_kinds_are_rejected_with_the_valid_list() -> None:
    with pytest.raises(ValueError, match=r"'teapot'.*banana"):
        objects.target_shape("teapot", 0.045)
    with pytest.raises(ValueError, match=r"'big'.*size"):
        objects.distractor_shape("big", 0.045)


def test_sample_separated_xy_keeps_footprints_apart() -> None:
    rng = np.random.default_rng(0)
    radii = (0.04, 0.05)
    for _ in range(200):
        xy = objects.sample_separated_xy(rng, (0.5, 0.0), (0.1, 0.2), radii, clearance=0.02)
        assert np.all(np.abs(xy - (0.5, 0.0)) <= (0.1, 0.2))
        assert np.linalg.norm(xy[0] - xy[1]) >= sum(radii) + 0.02


def test_sample_separated_xy_reports_impossible_layouts() -> None:
    with pytest.raises(RuntimeError, match="could not place object 1"):
        objects.sample_separated_xy(np.random.default_rng(0), (0, 0), (0.01, 0.01), (0.1, 0.1), max_tries=20)
