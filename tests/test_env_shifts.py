"""Test-time shifts (envs/shifts.py): each option changes only what it names, shows in the pictures, composes."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
import torch

from ttt_mc.envs import gallery, make_env, shifts
from ttt_mc.envs.factory import task_with_options
from ttt_mc.envs.pixmc_env import build_model
from ttt_mc.envs.tasks import TASKS


def compiled(name: str, **options) -> mujoco.MjModel:
    return build_model(task_with_options(name, options)[0])[0]


def geoms(model: mujoco.MjModel) -> dict[str, tuple]:
    """Every geom by name: type, size, pos, rgba, material (comparable tuples)."""
    out = {}
    for g in range(model.ngeom):
        body = model.geom_bodyid[g]
        unnamed = f"{model.body(body).name}#{g - model.body_geomadr[body]}"  # stable when other bodies gain geoms
        rows = np.round(np.concatenate([model.geom_size[g], model.geom_pos[g], model.geom_rgba[g]]), 6).tolist()
        out[model.geom(g).name or unnamed] = (int(model.geom_type[g]), *rows, int(model.geom_matid[g]))
    return out


def lights_and_cameras(model: mujoco.MjModel) -> dict[str, list]:
    return {
        "light": np.round(np.concatenate([model.light_dir, model.light_diffuse], axis=1), 6).tolist(),
        "headlight": np.round(np.concatenate([model.vis.headlight.ambient, model.vis.headlight.diffuse]), 6).tolist(),
        "camera": np.round(np.concatenate([model.cam_pos, model.cam_quat], axis=1), 6).tolist(),
    }


def changed_geoms(name: str, **options) -> set[str]:
    plain, shifted = geoms(compiled(name)), geoms(compiled(name, **options))
    return {g for g in plain.keys() | shifted.keys() if plain.get(g) != shifted.get(g)}


def first_frames(name: str, size: int = 48, **options) -> tuple[np.ndarray, np.ndarray]:
    env = make_env(name, 1, size, seed=0, **options)
    try:
        wrist = env.reset()["pixels"][0].numpy()
        return wrist, env.render_camera("overview", size)
    finally:
        env.close()


@pytest.mark.parametrize("value", shifts.SHIFT_VALUES["lighting"])
def test_lighting_changes_only_the_lights(value):
    assert changed_geoms("franka_reach", lighting=value) == set()
    plain, shifted = (
        lights_and_cameras(compiled("franka_reach")),
        lights_and_cameras(compiled("franka_reach", lighting=value)),
    )
    assert plain["camera"] == shifted["camera"]
    assert plain["light"] != shifted["light"]
    light = shifts.LIGHTING[value]
    assert (plain["headlight"] != shifted["headlight"]) == (light.intensity != 1.0)


@pytest.mark.parametrize("value", shifts.TABLE_SHIFT_VALUES["table_color"])
def test_table_color_changes_only_the_table(value):
    assert changed_geoms("franka_reach", table_color=value) == {"table"}
    table = compiled("franka_reach", table_color=value).geom("table")
    np.testing.assert_allclose(table.rgba[:3], shifts.TABLE_COLORS[value])


@pytest.mark.parametrize("value", shifts.TABLE_SHIFT_VALUES["table_texture"])
def test_table_texture_changes_only_the_table(value):
    assert changed_geoms("franka_reach", table_texture=value) == {"table"}
    model = compiled("franka_reach", table_texture=value)
    assert model.mat_texid[model.geom("table").matid[0], mujoco.mjtTextureRole.mjTEXROLE_RGB] >= 0


def test_table_color_and_texture_compose():
    model = compiled("franka_reach", table_texture="checker", table_color="red")
    material = model.geom("table").matid[0]
    np.testing.assert_allclose(model.mat_rgba[material][:3], shifts.TABLE_COLORS["red"])


@pytest.mark.parametrize("value", shifts.SHIFT_VALUES["background"])
def test_background_only_adds_visual_walls(value):
    added = changed_geoms("franka_reach", background=value)
    assert added and all(g.startswith("background_") for g in added)
    model = compiled("franka_reach", background=value)
    walls = [model.geom(g).id for g in added]
    assert not model.geom_contype[walls].any() and not model.geom_conaffinity[walls].any()


@pytest.mark.parametrize("value", shifts.SHIFT_VALUES["camera_jitter"])
@pytest.mark.parametrize("name", ["franka_reach", "kuka_reach"])
def test_camera_jitter_moves_only_the_wrist_camera_by_its_amount(name, value):
    assert changed_geoms(name, camera_jitter=value) == set()
    plain, shifted = compiled(name), compiled(name, camera_jitter=value)
    camera = TASKS[name].add_robot(mujoco.MjSpec()).camera
    offset_m, angle_deg = shifts.CAMERA_JITTER[value]
    moved = np.linalg.norm(shifted.camera(camera).pos - plain.camera(camera).pos)
    assert moved == pytest.approx(offset_m, abs=1e-9)
    dot = abs(np.dot(shifted.camera(camera).quat, plain.camera(camera).quat))
    assert np.rad2deg(2 * np.arccos(min(dot, 1.0))) == pytest.approx(angle_deg, abs=1e-4)
    np.testing.assert_array_equal(shifted.camera("overview").pos, plain.camera("overview").pos)


@pytest.mark.parametrize("value", shifts.REACH_SHIFT_VALUES["goal_color"])
def test_goal_color_changes_only_the_goal(value):
    assert changed_geoms("franka_reach", goal_color=value) == {"goal"}
    np.testing.assert_allclose(compiled("franka_reach", goal_color=value).geom("goal").rgba, shifts.GOAL_COLORS[value])


def test_reach_distractor_adds_a_sphere_away_from_the_goal_and_keeps_the_task():
    assert changed_geoms("franka_reach", distractor="sphere") == {"distractor"}
    plain = make_env("franka_reach", 64, pixels=False, seed=3)
    shifted = make_env("franka_reach", 64, pixels=False, seed=3, distractor="sphere")
    try:
        td_plain, td_shifted = plain.reset(), shifted.reset()
        torch.testing.assert_close(td_plain["state"], td_shifted["state"])  # same goals, robot, oracle state
        goal, sphere = shifted.sim.mocap_pos("goal"), shifted.sim.mocap_pos("distractor")
        assert np.all(np.linalg.norm(goal - sphere, axis=1) >= shifts.DISTRACTOR_MIN_GAP)
        from ttt_mc.envs.tasks.reach import FRANKA, GOAL_DELTA

        assert np.all(np.abs(sphere - FRANKA.goal_init) <= np.asarray(GOAL_DELTA) + 1e-12)
        action = torch.full((64, 9), 0.3)
        step_plain = plain.step(td_plain.set("action", action))["next"]
        step_shifted = shifted.step(td_shifted.set("action", action))["next"]
        torch.testing.assert_close(step_plain["reward"], step_shifted["reward"])
        first = sphere.copy()
        shifted.reset()
        assert not np.allclose(first, shifted.sim.mocap_pos("distractor")), "placed anew at each reset"
    finally:
        plain.close()
        shifted.close()


@pytest.mark.parametrize(
    "options",
    [{"lighting": "dim"}, {"table_color": "red"}, {"table_texture": "checker"}, {"background": "blue"}]
    + [{"camera_jitter": "large"}, {"goal_color": "blue"}, {"distractor": "sphere"}],
)
def test_each_shift_shows_in_the_pictures(options):
    plain_wrist, plain_overview = first_frames("franka_reach")
    wrist, overview = first_frames("franka_reach", **options)
    assert not np.array_equal(plain_overview, overview) or not np.array_equal(plain_wrist, wrist)


def test_scene_shifts_apply_to_every_task_family_and_table_shifts_to_the_tasks_on_the_table():
    assert changed_geoms("franka_pick", table_color="blue") == {"table"}
    assert changed_geoms("kuka_move", table_texture="speckle") == {"table"}
    assert changed_geoms("kuka_cabinet", lighting="dim") == set()
    env = make_env("franka_cabinet", 1, pixels=False, background="grey", camera_jitter="small")
    env.close()
    for name in ("franka_cabinet", "kuka_cabinet"):  # the cabinet stands on the floor: no table to paint
        assert not set(shifts.TABLE_SHIFTS) & set(shifts.task_shifts(TASKS[name]))
        with pytest.raises(ValueError, match=rf"unknown option 'table_color' for task '{name}'; valid options: "):
            make_env(name, 1, pixels=False, table_color="red")


def test_table_shift_survives_an_option_that_builds_the_task_anew():
    before = geoms(compiled("franka_pick", table_color="red", object="can"))
    assert before == geoms(compiled("franka_pick", object="can", table_color="red"))
    assert before["table"] == geoms(compiled("franka_pick", table_color="red"))["table"]


def test_none_is_the_plain_task():
    assert geoms(compiled("franka_reach", lighting=None, goal_color=None, distractor=None)) == geoms(
        compiled("franka_reach")
    )


@pytest.mark.parametrize(
    ("option", "value", "valid"),
    [("lighting", "disco", "bright"), ("table_color", "plaid", "wood"), ("camera_jitter", "huge", "small")]
    + [("goal_color", "purple", "yellow"), ("distractor", "cube", "sphere"), ("background", "sky", "white")],
)
def test_unknown_values_name_the_valid_ones(option, value, valid):
    with pytest.raises(ValueError, match=rf"unknown {option} '{value}'.*{valid}"):
        make_env("franka_reach", 1, pixels=False, **{option: value})


def test_shift_gallery_writes_each_shift_and_a_sheet(tmp_path):
    paths = gallery.write_shift_gallery(tmp_path, size=32)
    names = {p.name for p in paths}
    value_lists = (shifts.SHIFT_VALUES, shifts.TABLE_SHIFT_VALUES, shifts.REACH_SHIFT_VALUES)
    count = sum(len(values) for table in value_lists for values in table.values())
    assert len(paths) == 2 * count + 1 and "shifts.png" in names
    assert {"franka_reach_lighting-dim_wrist.png", "franka_reach_distractor-sphere_overview.png"} <= names
    assert "franka_reach_wrist.png" not in names, "the plain task's images belong to the main gallery"


def test_reach_options_stay_on_the_reach_tasks():
    with pytest.raises(ValueError, match=r"unknown option 'goal_color' for task 'franka_pick'.*lighting"):
        make_env("franka_pick", 1, pixels=False, goal_color="blue")
