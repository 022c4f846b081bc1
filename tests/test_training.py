"""Short real runs of each method on FrankaReach: what each method may change, run folders, resume, failures."""

from __future__ import annotations

import gc
import shutil
from contextlib import closing

import pytest
import torch
from hydra import compose, initialize_config_dir

from ttt_mc._paths import config_dir
from ttt_mc.assembly import builders
from ttt_mc.assembly.config import validate_config
from ttt_mc.assembly.run_dir import FROZEN_ENCODER, RunDir
from ttt_mc.errors import ConfigError
from ttt_mc.models import build_mae, weights_fingerprint
from ttt_mc.pretrain import warmup_decoder
from ttt_mc.training import TrainingDiverged, train
from ttt_mc.training import ppo as ppo_module

TINY = [
    "task=franka_reach",
    "scale.num_envs=2",
    "scale.horizon=8",
    "scale.image_size=32",
    "scale.num_workers=1",
    "scale.threads=1",  # the suite's two workers share two cores: one thread each
    "scale.physics_threads=1",
    "perf=exact",  # the compiled encoder's start-up is not what these tests check (test_fast_path.py)
    "scale.iterations=2",
    "scale.checkpoint_every=1",
    "ppo.epochs=2",
    "ppo.minibatches=2",
    "progress=false",
    "eval.every=0",
]


def tiny_cfg(method: str, *overrides: str):
    with initialize_config_dir(str(config_dir()), version_base=None):
        return compose("config", overrides=[f"method={method}", *TINY, *overrides])


def builtin_mae():
    return build_mae("vit_tiny", checkpoint="builtin", img_size=32)


def split_state(state: dict) -> tuple[dict, dict]:
    """Official MAE key layout: decoder_* and mask_token belong to the decoder, the rest to the encoder."""
    decoder = {k: v for k, v in state.items() if k.startswith(("decoder_", "mask_token"))}
    encoder = {k: v for k, v in state.items() if k not in decoder}
    return encoder, decoder


def assert_same(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for key in a:
        assert torch.equal(a[key], b[key]), key


def test_mvp_trains_the_policy_and_leaves_the_encoder_unchanged(tmp_path):
    rows = train(validate_config(tiny_cfg("mvp")), tmp_path)
    assert [row["iteration"] for row in rows] == [1, 2]
    assert rows[-1]["frames"] == 2 * 2 * 8
    state = RunDir(tmp_path).load_checkpoint()
    assert state["mae"] is None, "a frozen encoder is not saved: the config rebuilds it"
    assert state[FROZEN_ENCODER] == weights_fingerprint(builtin_mae().state_dict()), "the weights it ended with"
    log_std = state["actor"]["module.1.module.log_std"]
    assert not torch.equal(log_std, torch.zeros_like(log_std)), "PPO moved the policy"


def test_ttt_changes_the_encoder_and_not_the_decoder(tmp_path):
    cfg = tiny_cfg("ttt", "method.ttt.every_k=1", "method.ttt.steps=2", "method.ttt.batch_size=8")
    rows = train(validate_config(cfg), tmp_path)
    assert all(row["ttt_loss"] != "" for row in rows)
    encoder, decoder = split_state(RunDir(tmp_path).load_checkpoint()["mae"])
    encoder0, decoder0 = split_state(builtin_mae().state_dict())
    assert_same(decoder, decoder0)
    moved = [key for key in encoder if not torch.equal(encoder[key], encoder0[key])]
    assert "blocks.0.attn.qkv.weight" in moved and "patch_embed.proj.weight" in moved
    assert "pos_embed" not in moved, "the sin-cos position embedding is fixed"


def test_oracle_needs_no_encoder_and_writes_a_run_folder(tmp_path):
    rows = train(validate_config(tiny_cfg("oracle")), tmp_path)
    run = RunDir(tmp_path)
    assert run.load_checkpoint()["mae"] is None
    assert {p.name for p in tmp_path.iterdir()} >= {"config.yaml", "metrics.csv", "checkpoint.pt", "curves.png"}
    lines = run.metrics.read_text().splitlines()
    assert len(lines) == 1 + len(rows) and lines[0].startswith("iteration,frames,")
    assert not list(tmp_path.glob(".*.tmp")), "no half-written files left behind"
    assert gc.get_freeze_count() == 0, "the run's objects go back to the collector when it returns"


def test_a_scene_shift_trains_as_it_evaluates(tmp_path, monkeypatch):
    """``+task.env.lighting=dim`` is checked by the envs' own reader, so training takes it as evaluation does, and
    the training env is built in the dim scene."""
    lights = []
    real_make_env = builders.make_env

    def recording_make_env(*args, **kwargs):
        env = real_make_env(*args, **kwargs)
        lights.append(env.model.light_diffuse.round(6).tolist())
        return env

    monkeypatch.setattr(builders, "make_env", recording_make_env)
    rows = train(validate_config(tiny_cfg("mvp", "+task.env.lighting=dim", "eval.every=0")), tmp_path)
    assert [row["iteration"] for row in rows] == [1, 2]
    assert RunDir(tmp_path).train_config().task.env["lighting"] == "dim"
    with closing(real_make_env("franka_reach", pixels=False, lighting="dim")) as dim:
        assert lights == [dim.model.light_diffuse.round(6).tolist()]


def test_resume_continues_where_the_run_stopped(tmp_path):
    train(validate_config(tiny_cfg("oracle")), tmp_path)
    rows = train(validate_config(tiny_cfg("oracle", f"resume={tmp_path}", "scale.iterations=3")), tmp_path)
    assert [row["iteration"] for row in rows] == [1, 2, 3]
    assert [row["frames"] for row in rows] == [16, 32, 48]
    assert RunDir(tmp_path).load_checkpoint()["iteration"] == 3


def test_a_run_folder_moved_elsewhere_resumes_and_logs_where_it_is(tmp_path):
    """A run carried to another folder or machine continues there: its TorchRL logs follow it."""
    first, moved = tmp_path / "first", tmp_path / "moved"
    train(validate_config(tiny_cfg("oracle")), first)
    shutil.move(first, moved)
    train(validate_config(tiny_cfg("oracle", f"resume={moved}", "scale.iterations=3")), moved)
    assert not first.exists(), "nothing written where the run used to be"
    assert RunDir(moved).load_checkpoint()["logger"]["log_dir"] == str(moved)


def test_nan_loss_stops_and_keeps_the_last_good_checkpoint(tmp_path, monkeypatch):
    calls = {"n": 0}
    original = ppo_module.normalize_advantage

    def poisoned(batch):
        calls["n"] += 1
        original(batch)
        if calls["n"] == 2:
            batch["advantage"] = torch.full_like(batch["advantage"], float("nan"))

    monkeypatch.setattr(ppo_module, "normalize_advantage", poisoned)
    with pytest.raises(TrainingDiverged, match="iteration 2.*last good checkpoint"):
        train(validate_config(tiny_cfg("oracle")), tmp_path)
    assert RunDir(tmp_path).load_checkpoint()["iteration"] == 1
    assert gc.get_freeze_count() == 0, "a run that raises leaves nothing frozen"


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("scale.num_envs=0", "scale.num_envs=0: expected a positive integer"),
        ("scale.horizon=-3", "scale.horizon=-3: expected a positive integer"),
        ("ppo.minibatches=3", "ppo.minibatches=3: expected a divisor of"),
        ("scale.image_size=40", "scale.image_size=40: expected a multiple of vit_tiny's patch size 16"),
        ("encoder.checkpoint=/nonexistent/mae.pth", "encoder.checkpoint='/nonexistent/mae.pth': .*not found"),
        ("logger=mlflowx", "logger='mlflowx': expected one of"),
    ],
)
def test_bad_input_fails_before_work_starts(tmp_path, override, message):
    with pytest.raises(ConfigError, match=message):
        train(validate_config(tiny_cfg("ttt", override)), tmp_path / "run")
    assert not (tmp_path / "run").exists(), "validated before the run folder is created"


def test_encoder_only_checkpoint_gets_a_decoder_warm_up_before_ttt(tmp_path, monkeypatch):
    state = build_mae("vit_tiny", img_size=32).state_dict()
    encoder_only = {k: v for k, v in state.items() if not k.startswith(("decoder_", "mask_token"))}
    path = tmp_path / "mae_pretrain_vit_tiny.pth"
    torch.save({"model": encoder_only}, path)
    seen = {}

    def spy(mae, frames, steps, **kwargs):
        seen["before"] = {k: v.clone() for k, v in mae.state_dict().items()}
        seen["losses"] = warmup_decoder(mae, frames, steps, **kwargs)
        seen["after"] = {k: v.clone() for k, v in mae.state_dict().items()}
        seen["frames"] = frames
        return seen["losses"]

    monkeypatch.setattr(builders, "warmup_decoder", spy)
    cfg = tiny_cfg(
        "ttt", f"encoder.checkpoint={path}", "method.ttt.decoder_warmup_steps=3", "method.ttt.decoder_warmup_frames=8"
    )
    with pytest.warns(UserWarning, match="warming up the MAE decoder.*has no decoder"):
        train(validate_config(cfg), tmp_path / "run")
    assert seen["frames"].shape == (8, 3, 32, 32) and seen["frames"].dtype == torch.uint8
    assert len(seen["losses"]) == 3
    encoder_before, decoder_before = split_state(seen["before"])
    encoder_after, decoder_after = split_state(seen["after"])
    assert_same(encoder_before, encoder_only)  # the checkpoint was loaded
    assert_same(encoder_after, encoder_before)  # and stayed frozen during the warm-up
    assert any(not torch.equal(decoder_after[k], decoder_before[k]) for k in decoder_before), "the decoder trained"


def test_reward_scale_overrides_reach_the_env():
    from ttt_mc.assembly.builders import build_env, task_options

    cfg = tiny_cfg("oracle", "task=kuka_cabinet", "task.reward_scales.open_pose_reward=1.5")
    env = build_env(
        "kuka_cabinet", num_envs=1, image_size=32, pixels=False, seed=0, num_workers=1, options=task_options(cfg.task)
    )
    try:
        assert env.base_env.task.reward_scales["open_pose_reward"] == 1.5
        assert env.base_env.task.reward_scales["goal_dist_reward"] == 6.0
    finally:
        env.close()


@pytest.mark.parametrize("task", ["franka_pick", "kuka_move"])
def test_task_variant_overrides_reach_the_scene(task):
    cfg = tiny_cfg("oracle", f"task={task}", "task.env.distractor=color", "task.env.object=mug")
    assert builders.task_options(cfg.task) == {
        "distractor": "color",
        "object": "mug",
        "reward_scales": dict(cfg.task.reward_scales),
    }
    options = builders.task_options(cfg.task)
    with closing(
        builders.build_env(task, num_envs=1, image_size=32, pixels=False, seed=0, num_workers=1, options=options)
    ) as env:
        bodies = {env.base_env.model.body(i).name for i in range(env.base_env.model.nbody)}
    assert any("distractor" in name for name in bodies), sorted(bodies)


def one_loss_backward(cfg, mae, loss_term: str):
    """Collect one 8-step batch on 2 envs with ``cfg``'s policy and back-propagate one term of its PPO loss:
    (policy, batch)."""
    from ttt_mc.assembly.from_config import env_from_config, loss_from_config, policy_from_config

    env = env_from_config(cfg, num_envs=2, seed=0)
    try:
        policy = policy_from_config(cfg, env, mae, torch.device("cpu"))
        loss, gae = loss_from_config(cfg, policy)
        collector = builders.build_collector(env, policy.rollout_policy, frames_per_batch=8, device="cpu")
        batch = next(iter(collector))
        batch = ppo_module.compute_advantages(batch, gae, policy.feature_extractor, timeout_is_terminal=True)
        loss(batch.reshape(-1))[loss_term].backward()
    finally:
        collector.shutdown()
    return policy, batch


@pytest.mark.parametrize("shared", [True, False])
def test_the_value_loss_trains_the_embedding_only_when_it_is_shared(shared):
    cfg = tiny_cfg("mvp", f"ppo.shared_embedding={str(shared).lower()}")
    policy, _ = one_loss_backward(cfg, builtin_mae(), "loss_critic")
    actor = {id(p): name for name, p in policy.actor.named_parameters()}
    critic = {id(p): name for name, p in policy.critic.named_parameters()}
    shared_params = actor.keys() & critic.keys()
    assert bool(shared_params) == shared
    trained_by_value = {
        actor[id(p)] for p in policy.actor.parameters() if p.grad is not None and p.grad.abs().sum() > 0
    }
    if shared:  # the image projection and joint embedding
        assert trained_by_value == {actor[i] for i in shared_params} and len(trained_by_value) == 4 + 2
    else:
        assert not trained_by_value


def test_a_run_saved_before_ppo_image_feature_existed_builds_its_cls_policy(tmp_path):
    from omegaconf import OmegaConf, open_dict

    from ttt_mc.assembly.from_config import env_from_config, policy_from_config

    saved = tiny_cfg("mvp")
    with open_dict(saved):
        del saved.ppo["image_feature"]  # as in the config.yaml of a run folder written before the setting
    OmegaConf.save(saved, tmp_path / "config.yaml")
    cfg = RunDir(tmp_path).train_config()
    env = env_from_config(cfg, num_envs=2, seed=0)
    try:
        policy = policy_from_config(cfg, env, builtin_mae(), torch.device("cpu"))
    finally:
        env.close()
    assert policy.feature_extractor.module.feature == "cls"
    assert policy.actor.module[0].module[0].module.proj.in_features == 192


def test_a_patch_grid_policy_caches_every_patch_token_and_trains_its_projection_on_them():
    mae = builtin_mae()
    policy, batch = one_loss_backward(tiny_cfg("mvp", "ppo.image_feature=patch_grid"), mae, "loss_objective")
    patches = mae.encoder.num_patches  # 4 at 32 px
    assert batch["image_feature"].shape == (2, 4, patches, mae.encoder.embed_dim)
    first = batch["pixels"][:, 0]
    expected = policy.feature_extractor.module(first)
    assert torch.equal(batch["image_feature"][:, 0], expected)
    projector = policy.actor.module[0].module[0].module  # embedding -> image projection
    assert projector.proj.in_features == patches * mae.encoder.embed_dim
    # every patch token reaches the policy loss: each token's block of projection weights has a gradient
    grad = projector.proj.weight.grad.reshape(-1, patches, mae.encoder.embed_dim)
    assert (grad.abs().sum(dim=(0, 2)) > 0).all()


def test_a_joint_input_of_state_gives_the_pixel_policy_the_oracle_state_beside_its_pixels():
    """The diagnostic ``ppo.joint_input=state``: the joint embedding reads the whole oracle state (proprio first,
    then the task's parts), and the policy loss reaches the task's columns too; the default reads proprio."""
    default, _ = one_loss_backward(tiny_cfg("mvp"), builtin_mae(), "loss_objective")
    policy, batch = one_loss_backward(tiny_cfg("mvp", "ppo.joint_input=state"), builtin_mae(), "loss_objective")
    proprio, state = batch["proprio"].shape[-1], batch["state"].shape[-1]
    assert state > proprio
    for built, key, width in ((default, "proprio", proprio), (policy, "state", state)):
        joint = built.actor.module[0].module[1]  # embedding -> joint embedding
        assert joint.in_keys == [key] and joint.module.linear.in_features == width
    grad = policy.actor.module[0].module[1].module.linear.weight.grad
    assert (grad[:, proprio:].abs().sum(dim=0) > 0).all(), "every task column reaches the policy loss"
