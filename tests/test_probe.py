"""Representation probe: ridge read-outs, the camera projection, probe frames and the CLI, on tiny inputs."""

import dataclasses
import math

import mujoco
import numpy as np
import pytest
import torch
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from ttt_mc._cli import typed_settings
from ttt_mc._paths import config_dir
from ttt_mc.envs import make_env
from ttt_mc.envs.assets.cabinet import HANDLE_GRASP_OFFSET, HANDLE_HALF_Y
from ttt_mc.envs.assets.objects import FRANKA_CUBE_EDGE, KUKA_CUBE_EDGE
from ttt_mc.envs.camera import project_to_image, projected_diameter
from ttt_mc.envs.constants import GOAL_RADIUS
from ttt_mc.envs.pixmc_env import build_model
from ttt_mc.envs.sim import load_render_state
from ttt_mc.envs.tasks import TASKS
from ttt_mc.errors import ConfigError, UserError
from ttt_mc.models import build_mae
from ttt_mc.probe import augmented as probe_augmented
from ttt_mc.probe import collect_probe_frames, fit_ridge, r2_score
from ttt_mc.probe.alignment import aligned_test_features
from ttt_mc.probe.encoders import POSITION_EMBEDDINGS, adapted_copy, run_weights, with_weights
from ttt_mc.probe.features import FEATURES, encoder_features, pixel_features
from ttt_mc.probe.figure import FigureSettings, figure_rows
from ttt_mc.probe.results import read_probe_json
from ttt_mc.probe.ridge import ridge_solutions
from ttt_mc.probe.settings import ProbeConfig
from ttt_mc.probe.study import frames_for, print_table, run, target_size_line
from ttt_mc.typed_config import typed_config


def planted(n, dim=40, targets=2, seed=0):
    g = torch.Generator().manual_seed(seed)
    x = torch.randn(n, dim, generator=g) * torch.linspace(0.1, 3.0, dim)  # unevenly scaled features
    w = torch.randn(dim, targets, generator=g)
    return x, x @ w + 0.1 * torch.randn(n, targets, generator=g), torch.randn(n, targets, generator=g)


def test_ridge_recovers_a_planted_linear_signal_and_not_noise():
    x, signal, noise = planted(700)
    fit, val, test = slice(0, 400), slice(400, 550), slice(550, 700)
    probe = fit_ridge(x[fit], signal[fit], x[val], signal[val])
    assert (r2_score(probe.predict(x[test]), signal[test]) > 0.99).all()
    assert probe.alpha < 1.0
    on_noise = fit_ridge(x[fit], noise[fit], x[val], noise[val])
    assert (r2_score(on_noise.predict(x[test]), noise[test]) < 0.05).all()
    assert on_noise.alpha > probe.alpha  # validation asks for a stronger penalty when there is nothing to find


@pytest.mark.parametrize("dim", [12, 90])  # fewer features than samples (primal form), more (dual form)
def test_ridge_solutions_equal_the_direct_solve(dim):
    x, y, _ = planted(40, dim=dim)
    for probe in ridge_solutions(x, y, [1e-2, 1.0]):
        z = (x.double() - probe.mean) / probe.std
        penalty = probe.alpha * len(x) * torch.eye(dim, dtype=torch.float64)
        direct = torch.linalg.solve(z.T @ z + penalty, z.T @ (y.double() - probe.bias))
        assert torch.allclose(probe.weight, direct, atol=1e-8)


def test_r2_score_and_ridge_input_errors():
    y = torch.tensor([[1.0, 2.0], [2.0, 0.0], [3.0, 4.0]])
    assert torch.allclose(r2_score(y, y), torch.ones(2, dtype=torch.float64))
    assert torch.allclose(r2_score(y.mean(0).expand(3, 2), y), torch.zeros(2, dtype=torch.float64))
    with pytest.raises(ValueError, match="at least 2 fitting and 2 validation samples, got 1, 3"):
        fit_ridge(y[:1], y[:1], y, y)
    with pytest.raises(ValueError, match=r"targets must be \(N, K\)"):
        fit_ridge(y, y[:, 0], y, y[:, 0])


def test_camera_projection_centre_edges_and_behind():
    env = make_env("franka_reach", num_envs=4, pixels=False, seed=0)
    try:
        camera = env.robot.camera
        fovy = env.model.cam_fovy[env.model.camera(camera).id]
        pos, axes = (a[0].copy() for a in env.sim.camera_pose(camera))
        data = mujoco.MjData(env.model)  # the pose agrees with MuJoCo's own for this state
        load_render_state(env.model, data, env.sim.render_state()[0])
        np.testing.assert_allclose(data.cam_xpos[env.model.camera(camera).id], pos, atol=1e-12)
        half_width = 0.5 * math.tan(math.radians(fovy) / 2)  # at 0.5 m in front
        ahead = pos - 0.5 * axes[:, 2]
        points = np.stack(
            [
                ahead,  # centre
                ahead + 0.8 * half_width * axes[:, 0] + 0.8 * half_width * axes[:, 1],  # right, up: inside
                ahead + 1.2 * half_width * axes[:, 0],  # right of the image
                pos + 0.5 * axes[:, 2],  # behind the camera
            ]
        )
        same_pose = env.sim.render_state()[0]
        env.sim.batch.state[:] = env.sim.batch.state[0]  # all four envs in env 0's state
        env.sim.forward(np.arange(4))
        assert np.allclose(env.sim.render_state(), same_pose)
        uv, in_view = project_to_image(env.sim, camera, points)
    finally:
        env.close()
    np.testing.assert_allclose(uv[0], [0.5, 0.5], atol=1e-9)
    np.testing.assert_allclose(uv[1], [0.9, 0.1], atol=1e-9)
    assert uv[2, 0] > 1.0
    assert in_view.tolist() == [True, True, False, False]


def test_projected_diameter_shrinks_with_distance_and_matches_the_pinhole():
    env = make_env("franka_reach", num_envs=3, pixels=False, seed=0)
    try:
        camera = env.robot.camera
        focal = 0.5 / math.tan(math.radians(env.model.cam_fovy[env.model.camera(camera).id]) / 2)
        env.sim.batch.state[:] = env.sim.batch.state[0]
        env.sim.forward(np.arange(3))
        pos, axes = env.sim.camera_pose(camera)
        centres = pos - np.array([0.2, 0.4, 0.01])[:, None] * axes[:, :, 2]  # on the axis, 0.2 / 0.4 m, inside
        diameter = projected_diameter(env.sim, camera, centres, radius=0.02)
    finally:
        env.close()
    np.testing.assert_allclose(diameter[:2], 2 * focal * 0.02 / np.sqrt(np.array([0.2, 0.4]) ** 2 - 0.02**2))
    assert diameter[0] == pytest.approx(2 * diameter[1], rel=0.01) and np.isinf(diameter[2])


def test_probe_frames_say_where_the_green_goal_is():
    env = make_env("franka_reach", num_envs=4, image_size=32, seed=3, episode_length=40)
    try:
        frames = collect_probe_frames(env, 96, scripted_prob=1.0, every=2, seed=0)
    finally:
        env.close()
    assert frames.pixels.shape == (96, 3, 32, 32) and frames.pixels.dtype == torch.uint8
    assert frames.task_state.shape == (96, 9) and set(frames.in_view.unique().tolist()) <= {0.0, 1.0}
    assert sorted(frames.env_index.unique().tolist()) == [0, 1, 2, 3]
    visible = frames.in_view[:, 0] > 0.5
    assert visible.sum() >= 8  # the scripted reach brings the goal into view
    u, v = (frames.target_uv[visible] * 32).long().clamp(0, 31).T
    rgb = frames.pixels[visible][torch.arange(len(u)), :, v, u].int()  # the pixel the goal centre projects to
    greenish = (rgb[:, 1] > rgb[:, 0] + 20) & (rgb[:, 1] > rgb[:, 2] + 20)
    assert greenish.float().mean() > 0.8
    size_px = frames.target_diameter[visible, 0] * 32
    central = ((frames.target_uv[visible] - 0.5).abs().max(1).values < 0.2) & (size_px > 8)  # whole and large
    green_pixels = (frames.pixels[visible, 1].int() > frames.pixels[visible, 0].int() + 20).sum((1, 2)).float()
    disc_diameter = 2 * (green_pixels / math.pi).sqrt()  # partly covered pixels at its rim count whole: a bit more
    assert central.sum() >= 4
    ratio = (disc_diameter[central] / size_px[central]).median().item()
    assert 1.0 <= ratio <= 1.25
    median = size_px.double().quantile(0.5).item()
    line = target_size_line(frames, image_size=32, patch_size=16, target="goal")
    expected = f"goal's projected diameter where in view: median {median:.1f} px = {median / 16:.2f} patches"
    assert line.startswith(expected)


def test_each_task_names_what_its_camera_must_show_with_a_bounding_sphere_in_its_body_frame():
    expected = {
        "franka_reach": ("goal", [0.0, 0.0, 0.0], GOAL_RADIUS),  # the sphere itself
        "franka_pick": ("object", [0.0, 0.0, 0.0], FRANKA_CUBE_EDGE * math.sqrt(3) / 2),  # the cube's half-diagonal
        "kuka_pick": ("object", [0.0, 0.0, 0.0], KUKA_CUBE_EDGE * math.sqrt(3) / 2),
    }
    for name, (target, centre, radius) in expected.items():
        task = TASKS[name]
        model, _ = build_model(task)
        assert list(task.view_targets) == [target]
        found_centre, found_radius = task.view_targets[target].bounding_sphere(model)
        np.testing.assert_allclose(found_centre, centre, atol=1e-12)
        assert found_radius == pytest.approx(radius, rel=1e-9)
    model, _ = build_model(TASKS["franka_cabinet"])
    centre, radius = TASKS["franka_cabinet"].view_targets["handle"].bounding_sphere(model)
    np.testing.assert_allclose(centre, HANDLE_GRASP_OFFSET, atol=0.002)  # about where the fingers close on it
    assert HANDLE_HALF_Y < radius < 1.2 * HANDLE_HALF_Y  # about half the bar's length
    assert list(TASKS["franka_move"].view_targets) == ["object", "goal"]


@pytest.mark.parametrize(
    ("task", "target", "colour"),
    [("franka_pick", None, "blue"), ("franka_cabinet", None, "grey"), ("franka_move", "goal", "green")],
)
def test_probe_frames_say_where_each_tasks_object_is(task, target, colour):
    """The scripted controller homes in on the cube, the handle, the goal: each in view often, with a positive
    size, its centre inside the image and drawn in its colour there (the cube blue, the handle grey)."""
    env = make_env(task, num_envs=4, image_size=32, seed=0, episode_length=40)
    try:
        frames = collect_probe_frames(env, 96, scripted_prob=1.0, every=2, target=target, seed=0)
        with pytest.raises(ValueError, match=rf"^target='drawer': task '{task}' shows no such thing; expected one of"):
            collect_probe_frames(env, 8, target="drawer")
    finally:
        env.close()
    visible = frames.in_view[:, 0] > 0.5
    assert visible.sum() >= 16
    assert ((frames.target_uv[visible] >= 0) & (frames.target_uv[visible] < 1)).all()
    assert (frames.target_diameter[visible] > 0).all()
    u, v = (frames.target_uv[visible] * 32).long().T
    r, g, b = frames.pixels[visible][torch.arange(len(u)), :, v, u].int().T
    drawn = {
        "blue": b > r + 40,
        "grey": ((r - g).abs() < 12) & ((g - b).abs() < 12),
        "green": (g > r + 20) & (g > b + 20),
    }[colour]
    assert drawn.float().mean() > 0.8


PROBE_QUICK = ["image_size=32", "num_envs=8", "frames=128", "test_frames=64", "episode_length=40", "every=2"]


def probe_config(*overrides: str) -> ProbeConfig:
    """``conf/probe.yaml`` at :data:`PROBE_QUICK`'s tiny sizes, with ``overrides``."""
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        cfg = compose("probe", overrides=[*PROBE_QUICK, *overrides])
    return typed_config(ProbeConfig, cfg)


def test_the_probe_collects_its_frames_in_the_tasks_shifted_scene(capsys):
    plain = frames_for(probe_config(), 32, seed=3)
    dim = probe_config("+task.env.lighting=dim")
    shifted = frames_for(dim, 32, seed=3)
    assert torch.equal(shifted.target_uv, plain.target_uv)  # the same episodes, only the light differs
    assert shifted.pixels.float().mean() < 0.8 * plain.pixels.float().mean()
    print_table({}, shifted, dim)
    assert capsys.readouterr().out.startswith("franka_reach (lighting=dim), 32 px: 32 test frames")
    with pytest.raises(UserError, match=r"task.env.episode_length=20: the probe's episodes are set by episode_length"):
        frames_for(probe_config("task.env.episode_length=20"), 32, seed=3)
    with pytest.raises(UserError, match=r"task.env: unknown lighting 'purple'; valid values: \['bright', 'dim'"):
        run(probe_config("+task.env.lighting=purple"))


def score_tuples(rows: dict) -> dict:
    """(encoder, feature) -> its scores as a tuple, for np.testing.assert_equal (which takes NaN for NaN)."""
    return {key: dataclasses.astuple(scores) for key, scores in rows.items()}


ONE_TTT_STEP = ["ttt.rounds=1", "ttt.steps=1", "ttt.batch_size=8"]


def test_a_transfer_to_the_plain_scene_scores_as_the_plain_probe_and_a_shift_adds_its_rows(capsys, tmp_path):
    plain = run(probe_config(*ONE_TTT_STEP, "+transfer.lighting=null"))
    for name in ("builtin", "random init"):
        for feature in FEATURES:  # the same frames, encoder and read-out: the same scores
            np.testing.assert_equal(
                dataclasses.astuple(plain[f"transfer: {name}", feature]), dataclasses.astuple(plain[name, feature])
            )
    capsys.readouterr()
    shifted = run(probe_config(*ONE_TTT_STEP, "+transfer.lighting=dim", f"json={tmp_path / 'dim.json'}"))
    out = capsys.readouterr().out
    written = read_probe_json(tmp_path / "dim.json")
    assert written.transfer == {"lighting": "dim"}
    transfer = {(name.removeprefix("transfer: "), f): s for (name, f), s in shifted.items() if "transfer:" in name}
    np.testing.assert_equal(score_tuples(written.transfer_rows), score_tuples(transfer))  # NaN (u, v unmeasured) too
    assert "franka_reach (lighting=dim), 32 px: 64 test frames" in out and "read-outs fitted on the plain scene" in out
    assert ("transfer: builtin + 1 TTT rounds on the shifted frames", "cls") in shifted
    assert shifted["transfer: builtin", "cls"] != shifted["builtin", "cls"]  # the dim frames read otherwise
    for variant in ("recolor", "recolor_diagonal", "gradient"):
        assert (f"transfer: builtin + feature alignment ({variant}) to the plain frames' moments", "cls") in shifted
    assert "feature alignment: moment distance of the shifted test cls to the plain fitting frames': none" in out
    with pytest.raises(UserError, match=r"task.env \+ transfer: unknown lighting 'purple'"):
        run(probe_config(*ONE_TTT_STEP, "+transfer.lighting=purple"))


def test_an_augmented_read_out_is_fitted_on_the_views_and_scored_on_both_scenes(monkeypatch):
    shifted = run(probe_config("ttt.rounds=0", "+transfer.lighting=dim", "augments=[color_jitter,random_conv]"))
    for augment in ("color_jitter", "random_conv"):
        for table in ("", "transfer: "):
            assert (
                shifted[f"{table}builtin, read-out fitted with {augment} views", "cls"]
                != shifted[f"{table}builtin", "cls"]
            ), "the views change what the read-out is fitted on"
    seen = []

    def unchanged_views(*args, **kwargs):  # an augmentation that returns the frames it is given
        return lambda frames, generator=None: seen.append(len(frames)) or frames

    monkeypatch.setattr(probe_augmented, "augmentation_from_settings", unchanged_views)
    same = run(probe_config("ttt.rounds=0", "augments=[shift]"))
    assert seen == [96, 32], "one view of each fitting and validation frame (the last quarter of 8 envs validate)"
    np.testing.assert_allclose(  # the same frames twice: the same read-out up to the standardisation's n - 1
        dataclasses.astuple(same["builtin, read-out fitted with shift views", "cls"]),
        dataclasses.astuple(same["builtin", "cls"]),
        atol=0.02,
    )
    with pytest.raises(ConfigError, match=r"augments=\['blur'\]: expected a list of augmentations, each one of shift"):
        probe_config("augments=[blur]")


def test_the_alignment_rows_bring_the_shifted_moments_to_the_plain_ones_and_leave_the_encoder():
    torch.manual_seed(0)
    mae = build_mae("vit_tiny", None, img_size=32, depth=2, embed_dim=32, num_heads=2)
    before = {k: v.clone() for k, v in mae.encoder.state_dict().items()}
    generator = torch.Generator().manual_seed(0)
    plain = torch.randint(0, 256, (96, 3, 32, 32), generator=generator, dtype=torch.uint8)
    shifted = (plain[:64] * 0.4).to(torch.uint8)
    ttt = probe_config("ttt.rounds=2", "ttt.steps=3", "ttt.batch_size=16", "ttt.optimizer=adam", "ttt.lr=1e-2").ttt
    rows, trace = aligned_test_features(mae.encoder, plain, shifted, shifted, dataclasses.replace(ttt, align_prior=0),
                                        autocast=False)  # fmt: skip
    assert set(rows) == {"recolor", "recolor_diagonal", "gradient"} and all(z.shape == (64, 32) for z in rows.values())
    assert trace.distances["recolor"] < 1e-3 * trace.distances["none"], "re-coloured on their own moments: exact"
    assert trace.distances["recolor"] < trace.distances["recolor_diagonal"] < trace.distances["none"]
    assert trace.distances["gradient"] < trace.distances["none"] and trace.weight_change > 0
    assert all(torch.equal(before[k], v) for k, v in mae.encoder.state_dict().items()), "a copy adapted"
    rows, trace = aligned_test_features(mae.encoder, plain, shifted, shifted, dataclasses.replace(ttt, rounds=0),
                                        autocast=False)  # fmt: skip
    assert set(rows) == {"recolor", "recolor_diagonal"} and trace.first_loss is None and "gradient" not in trace.line()


def test_the_probe_reads_a_pick_tasks_object_and_refuses_a_target_the_task_lacks(capsys):
    table = run(probe_config("task=franka_pick", "ttt.rounds=0"))
    out = capsys.readouterr().out
    assert out.startswith("franka_pick, 32 px: 64 test frames, object in view in ")
    assert "\nobject's projected diameter where in view: median " in out and "| object u: R^2 | object v: R^2 |" in out
    assert all(0.0 <= s.in_view_accuracy <= 1.0 and math.isfinite(s.u_r2) for s in table.values())
    with pytest.raises(UserError, match=r"^target='goal': task 'franka_pick' shows no such thing; expected one of"):
        run(probe_config("task=franka_pick", "target=goal"))


def test_pixel_features_average_each_channel_over_the_grid():
    frames = torch.zeros(2, 3, 32, 32, dtype=torch.uint8)
    frames[1, 1, 0:4, 8:16] = 255  # green, the top-right half of grid cell (0, 1) at grid 4 (8 x 8 cells)
    features = pixel_features(frames, grid=4).reshape(2, 3, 4, 4)
    assert features.shape == (2, 3, 4, 4) and features[0].abs().sum() == 0
    assert features[1, 1, 0, 1] == pytest.approx(0.5) and features[1].sum() == pytest.approx(0.5)


def test_probe_cli_prints_a_row_per_encoder_and_feature_and_writes_what_the_figure_reads(capsys, tmp_path):
    path = tmp_path / "results" / "probe.json"
    table = run(probe_config(*ONE_TTT_STEP, f"json={path}"))
    assert [key[1] for key in table] == ["cls", "mean_patch", "patch_grid"] * 3 + ["16x16 mean"]
    assert all(0.0 <= s.in_view_accuracy <= 1.0 and math.isfinite(s.task_state_r2) for s in table.values())
    out = capsys.readouterr().out
    assert "| builtin + 1 TTT rounds | mean_patch |" in out and "goal in view in" in out
    assert "\nTTT: 1 rounds, reconstruction loss " in out and "% (relative L2)" in out
    assert out.endswith(f"written: {path}\n")
    written = read_probe_json(path)
    assert (written.task, written.target, written.image_size, written.transfer) == ("franka_reach", "goal", 32, {})
    np.testing.assert_equal(score_tuples(written.rows), score_tuples(table))
    assert written.transfer_rows == {}
    figure = typed_settings("probe_figure", [f"tables=[{path}]"], FigureSettings)
    drawn = {(row.name, "cls"): row.scores for row in figure_rows(figure)}
    cls = {(name.replace("TTT rounds", "TTT rounds (probe)"), f): s for (name, f), s in table.items() if f == "cls"}
    np.testing.assert_equal(score_tuples(drawn), score_tuples(cls))  # the TTT row labelled by its file, in order
    assert list(drawn) == list(cls)


def test_patch_grid_keeps_each_token_in_its_place_and_averages_to_the_mean_patch():
    torch.manual_seed(0)
    encoder = build_mae("vit_tiny", None, img_size=32).encoder
    frames = torch.randint(0, 256, (3, 3, 32, 32), dtype=torch.uint8)
    features = encoder_features(encoder, frames, autocast=False)
    patches = features["patch_grid"].reshape(3, 4, 192)  # 32 px / patch 16: a 2 x 2 grid
    assert torch.allclose(patches.mean(1), features["mean_patch"], atol=1e-5)
    frames[1, :, :16, :16] = 0  # frame 1's top-left patch only: attention spreads it, but it moves most there
    changed = encoder_features(encoder, frames, autocast=False)["patch_grid"].reshape(3, 4, 192)
    assert torch.equal(changed[[0, 2]], patches[[0, 2]])
    assert (changed[1, 0] - patches[1, 0]).abs().max() > (changed[1, 1:] - patches[1, 1:]).abs().max()


def probe_ttt(*overrides):
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        return typed_config(ProbeConfig, compose("probe", overrides=list(overrides))).ttt


def test_the_probe_takes_every_ttt_option_of_the_method():
    paper = OmegaConf.load(config_dir() / "ttt" / "paper.yaml")
    assert {**OmegaConf.to_container(paper), "rounds": 20, "steps": 16} == dataclasses.asdict(probe_ttt())
    ttt = probe_ttt("ttt.rounds=20", "ttt.steps=64", "ttt.trainable=norms", "ttt.anchor=features")
    assert (ttt.rounds, ttt.steps, ttt.trainable, ttt.anchor) == (20, 64, "norms", "features")


@pytest.mark.parametrize("name", ["rounds", "steps", "batch_size", "mask_ratio", "optimizer", "lr", "anchor"])
def test_the_probe_takes_its_ttt_round_from_the_yaml_and_has_no_defaults_of_its_own(name):
    """The round's keys must be given (conf/ttt/paper.yaml, conf/probe.yaml): the settings repeat no default."""
    with pytest.raises(ConfigError, match=rf"^ttt.{name} is missing: expected "):
        probe_ttt(f"~ttt.{name}")
    settings = probe_ttt("ttt.steps=3", "ttt.anchor=weights")
    assert (settings.steps, settings.anchor, settings.batch_size) == (3, "weights", 64)


def test_probe_ttt_block_states_the_steps_of_a_cpu_long_run():
    """conf/probe.yaml's comment says how many rounds and steps a scale=cpu_long run's TTT takes: check it."""
    from ttt_mc.ttt import TTTSettings

    method = TTTSettings.paper()
    scale = OmegaConf.load(config_dir() / "scale" / "cpu_long.yaml")
    rounds = scale.iterations // method.every_k
    steps = method.steps_for(scale.num_envs * scale.horizon)
    assert f"ttt.rounds={rounds} ttt.steps={steps}" in (config_dir() / "probe.yaml").read_text()


def test_the_probes_ttt_copy_adapts_as_the_variant_says_and_leaves_the_packaged_encoder():
    torch.manual_seed(0)
    mae = build_mae("vit_tiny", None, img_size=32, depth=2, embed_dim=32, num_heads=2)
    frames = torch.randint(0, 256, (8, 3, 32, 32), dtype=torch.uint8, generator=torch.Generator().manual_seed(0))
    before = {name: p.detach().clone() for name, p in mae.encoder.named_parameters()}
    ttt = probe_ttt("ttt.rounds=2", "ttt.steps=1", "ttt.batch_size=4", "ttt.trainable=norms", "ttt.mask_ratio=0.5")
    adapted, trace = adapted_copy(mae, frames, ttt, autocast=False)
    moved = {n for n, p in adapted.encoder.named_parameters() if not torch.equal(p.detach(), before[n])}
    assert moved and all(".norm" in f".{n}" for n in moved), moved
    change = sum((a.detach() - before[n]).double().pow(2).sum() for n, a in adapted.encoder.named_parameters())
    size = sum(p.detach().double().pow(2).sum() for p in mae.encoder.parameters())
    assert trace.weight_change == pytest.approx(float((change / size) ** 0.5)) and trace.weight_change > 0
    assert trace.first_loss > 0 and trace.last_loss > 0
    assert trace.line(2).startswith("TTT: 2 rounds, reconstruction loss ")
    assert adapted_copy(mae, frames, probe_ttt("ttt.rounds=0"), autocast=False)[1] is None
    assert all(torch.equal(p, before[n]) for n, p in mae.encoder.named_parameters()), "the original is untouched"
    with pytest.raises(ValueError, match=r"^ttt.anchor='l2': expected one of none, weights, features$"):
        adapted_copy(mae, frames, probe_ttt("ttt.anchor=l2"), autocast=False)
    epoch = probe_ttt("ttt.rounds=1", "ttt.steps=epoch", "ttt.batch_size=4")  # one pass over the 8 frames: 2 steps
    assert epoch.steps_for(len(frames)) == 2 and adapted_copy(mae, frames, epoch, autocast=False)[1] is not None


def test_a_run_with_a_frozen_encoder_probes_as_the_packaged_one(tmp_path, train_tiny_reach):
    folder = str(train_tiny_reach(tmp_path, "method=mvp"))
    table = run(probe_config("ttt.rounds=0", f"run={folder}"))
    row = f"run {tmp_path.name}, iteration 1"
    assert [name for name, _ in table][::3] == ["builtin", "random init", row, "raw pixels"]
    scores = {name: [dataclasses.astuple(table[name, f]) for f in FEATURES] for name in (row, "builtin")}
    assert np.array_equal(scores[row], scores["builtin"], equal_nan=True)  # u, v: NaN where the goal is rarely in view


def test_the_probe_takes_the_weights_a_runs_ttt_left_at_the_probes_own_image_size(tmp_path, train_tiny_reach):
    folder = str(train_tiny_reach(tmp_path, "method=ttt", "method.ttt.every_k=1"))  # one round, at iteration 1
    weights, name = run_weights(folder)
    assert name == f"run {tmp_path.name}, iteration 1"
    packaged = build_mae("vit_tiny", "builtin", img_size=64)  # the run's frames were 32 px
    adapted = with_weights(packaged, weights, folder).state_dict()
    for key, value in packaged.state_dict().items():
        expected = value if key in POSITION_EMBEDDINGS else weights[key]
        assert torch.equal(adapted[key], expected), key
    assert not torch.equal(adapted["blocks.0.attn.qkv.weight"], packaged.state_dict()["blocks.0.attn.qkv.weight"])


def test_the_probe_refuses_a_run_without_an_encoder(tmp_path, train_tiny_reach):
    folder = str(train_tiny_reach(tmp_path, "method=oracle"))
    with pytest.raises(UserError, match=rf"^run={folder}: its checkpoint holds no encoder \(an oracle run\)"):
        run_weights(folder)
