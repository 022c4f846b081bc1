"""Object assets (training cube, test-time objects, distractors) and, later, the Pick/Move variants."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
import torch
from PIL import Image

from ttt_mc.envs import gallery, make_env
from ttt_mc.envs.assets import objects
from ttt_mc.envs.pixmc_env import build_model
from ttt_mc.envs.shifts import SHIFT_VALUES, one_at_a_time, task_shifts
from ttt_mc.envs.tasks import TASKS


def _world_with(name: str, shape: objects.ObjectShape, pos=(0.0, 0.0, 0.0)) -> mujoco.MjSpec:
    spec = mujoco.MjSpec()
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=(1, 1, 0.1))
    objects.add_free_object(spec, name, shape, pos)
    return spec


ALL_SHAPES = [("target", k) for k in objects.OBJECT_KINDS] + [("distractor", k) for k in objects.DISTRACTOR_KINDS]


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


# --- make_env options of the Pick/Move tasks ---


def _geoms_by_body(model: mujoco.MjModel) -> dict[str, list[tuple]]:
    """Every geom, grouped by body name, as comparable tuples (name, type, size, pos, rgba, mass share)."""
    out: dict[str, list[tuple]] = {}
    for g in range(model.ngeom):
        body = model.body(model.geom_bodyid[g]).name
        row = (model.geom(g).name, int(model.geom_type[g]), *np.round(model.geom_size[g], 6))
        row += (*np.round(model.geom_pos[g], 6), *np.round(model.geom_rgba[g], 6))
        out.setdefault(body, []).append(row)
    return out


def _compiled(name: str, **options) -> mujoco.MjModel:
    task = TASKS[name]
    for key, value in options.items():
        task = task.options[key](task, value)
    return build_model(task)[0]


@pytest.mark.parametrize("name", ["franka_pick", "franka_move"])
@pytest.mark.parametrize("kind", ["box", "can", "mug", "banana"])
def test_object_option_replaces_only_the_object_geoms(name: str, kind: str) -> None:
    base, variant = _geoms_by_body(_compiled(name)), _geoms_by_body(_compiled(name, object=kind))
    assert base.keys() == variant.keys()
    assert base["object"] != variant["object"]
    assert all(base[b] == variant[b] for b in base if b != "object")
    assert all(row[0].startswith(f"object_{kind}") for row in variant["object"])


@pytest.mark.parametrize("name", ["franka_pick", "franka_move"])
@pytest.mark.parametrize("kind", objects.DISTRACTOR_KINDS)
def test_distractor_option_adds_only_the_distractor(name: str, kind: str) -> None:
    base, variant = _geoms_by_body(_compiled(name)), _geoms_by_body(_compiled(name, distractor=kind))
    assert variant.keys() - base.keys() == {"distractor"} and base.keys() <= variant.keys()
    assert all(base[b] == variant[b] for b in base)


def test_options_compose_and_none_is_the_plain_task() -> None:
    both = _geoms_by_body(_compiled("franka_pick", object="can", distractor="shape"))
    assert both["object"] == _geoms_by_body(_compiled("franka_pick", object="can"))["object"]
    assert both["distractor"] == _geoms_by_body(_compiled("franka_pick", distractor="shape"))["distractor"]
    plain = _geoms_by_body(_compiled("franka_pick"))
    assert _geoms_by_body(_compiled("franka_pick", object=None, distractor=None)) == plain
    assert _geoms_by_body(_compiled("franka_pick", object="cube")) == plain


@pytest.mark.parametrize(("option", "value", "valid"), [("object", "teapot", "banana"), ("distractor", "big", "size")])
def test_unknown_option_values_raise_at_make_env(option: str, value: str, valid: str) -> None:
    with pytest.raises(ValueError, match=rf"'{value}'.*{valid}"):
        make_env("franka_pick", 1, pixels=False, **{option: value})


def test_cabinet_has_no_object_options() -> None:
    with pytest.raises(ValueError, match="unknown option 'object'"):
        make_env("franka_cabinet", 1, pixels=False, object="can")


@pytest.mark.parametrize("kind", objects.DISTRACTOR_KINDS)
def test_distractor_is_reset_on_the_table_without_overlap(kind: str) -> None:
    env = make_env("franka_pick", 32, pixels=False, seed=1, distractor=kind)
    env.reset()
    obj, dis = env.sim.body_pos("object"), env.sim.body_pos("distractor")
    target, distractor = objects.target_shape(None, 0.045), objects.distractor_shape(kind, 0.045)
    gap = np.linalg.norm(obj[:, :2] - dis[:, :2], axis=1)
    assert np.all(gap >= target.radius + distractor.radius + 0.02 - 1e-9)
    assert np.all(np.abs(dis[:, :2] - (0.5, 0.0)) <= (0.1, 0.2))
    np.testing.assert_allclose(dis[:, 2], 0.4 + distractor.half_height)
    td = env.rand_step(env.reset())  # nothing falls or explodes
    assert not td["next", "terminated"].any()


@pytest.mark.parametrize("kind", ["box", "can", "mug", "banana"])
def test_swapped_object_rests_and_uses_its_own_rest_height(kind: str) -> None:
    env = make_env("franka_pick", 2, pixels=False, seed=0, object=kind)
    td = env.reset()
    shape = objects.target_shape(kind, 0.045)
    np.testing.assert_allclose(td["state"][:, 26].numpy(), 0.4 + shape.half_height, atol=1e-6)
    for _ in range(20):
        td = env.step(td.set("action", torch.zeros(2, 9)))["next"]
    assert not td["terminated"].any()
    np.testing.assert_allclose(td["state"][:, 26].numpy(), 0.4 + shape.half_height, atol=3e-3)


# --- gallery ---


def test_shift_suites_list_each_option_value_once() -> None:
    assert one_at_a_time({}) == [{}]
    listed = one_at_a_time(TASKS["kuka_move"].shift_values)
    assert listed[0] == {} and len(listed) == 1 + 4 + 3
    assert {"object": "banana"} in listed and {"distractor": "size"} in listed
    assert one_at_a_time({"lighting": ("dim", "bright"), "background": ("white",)}, first_only=True) == [
        {},
        {"lighting": "dim"},
        {"background": "white"},
    ]


def test_every_task_takes_every_shift_of_its_suite() -> None:
    for name, task in TASKS.items():
        shifts = task_shifts(task)
        assert set(SHIFT_VALUES) <= set(shifts) and set(task.shift_values) <= set(task.options), name
        assert ("goal_color" in shifts) == name.endswith("_reach"), name
    for name in ("franka_reach", "franka_cabinet"):  # each builds (no rendering), on the table or not
        for options in one_at_a_time(task_shifts(TASKS[name]))[1:]:
            make_env(name, 1, pixels=False, **options).close()


def test_gallery_writes_both_views_per_variant_and_a_sheet(tmp_path) -> None:
    paths = gallery.write_gallery(tmp_path, size=32, tasks=["franka_pick"])
    names = {p.name for p in paths}
    assert len(paths) == 2 * 8 + 2 and {"gallery.png", "tasks.png"} <= names
    assert {"franka_pick_wrist.png", "franka_pick_object-mug_overview.png"} <= names
    wrist = np.asarray(Image.open(tmp_path / "franka_pick_wrist.png").convert("RGB"))
    assert wrist.shape == (32, 32, 3) and wrist.std() > 0  # a picture, not a blank
    with pytest.raises(ValueError, match="unknown task 'franka_nap'"):
        gallery.write_gallery(tmp_path, size=32, tasks=["franka_nap"])


def test_gallery_command_refuses_an_unknown_task_in_one_line_before_writing(tmp_path, capsys) -> None:
    with pytest.raises(SystemExit) as exit_info:
        gallery.main(["tasks=[franka_pick,franka_nap]", f"out={tmp_path / 'images'}"])
    err = capsys.readouterr().err
    assert exit_info.value.code == 2 and err.count("\n") == 1
    assert err.startswith("error: tasks=['franka_pick', 'franka_nap']: unknown task 'franka_nap'; expected names")
    assert not (tmp_path / "images").exists()
