"""Training with ``method.augment`` and ``method=scratch_conv``: tiny real runs, the consistency terms, the clean frames
evaluation sees, and PPO's gradient reaching the ConvNet."""

from __future__ import annotations

import pytest
import torch
from hydra import compose, initialize_config_dir
from test_training import TINY  # test_training.py's run

from ttt_mc._paths import config_dir
from ttt_mc.assembly.builders import AUGMENTED_FEATURE_KEY
from ttt_mc.assembly.config import validate_config
from ttt_mc.assembly.run_dir import RunDir
from ttt_mc.errors import ConfigError
from ttt_mc.models import compiled
from ttt_mc.models.convnet import ScratchConvNet, conv_sizes
from ttt_mc.training import ppo as ppo_module
from ttt_mc.training import train
from ttt_mc.training.consistency import DRAC_LOSSES, SVEA_LOSSES


def tiny_cfg(method: str, *overrides: str):
    with initialize_config_dir(str(config_dir()), version_base=None):
        return validate_config(compose("config", overrides=[f"method={method}", *TINY, *overrides]))


def logged_terms(rows: list[dict], names: tuple[str, ...]) -> list[float]:
    values = [row[name] for row in rows for name in names]
    assert all(isinstance(value, float) and value == value for value in values), values  # logged, finite
    return values


@pytest.mark.parametrize(
    ("method", "augment", "extra", "terms"),
    [
        ("mvp", "shift", (), DRAC_LOSSES),
        ("mvp", "color_jitter", (), DRAC_LOSSES),
        ("mvp", "random_conv", ("perf=fast",), DRAC_LOSSES),  # the lean update's minibatches keep the augmented view
        ("scratch_conv", "shift", ("perf=fast",), DRAC_LOSSES),  # and the pixels, for the ConvNet
        ("mvp", "overlay", ("method.augmentation.overlay_photos=8",), SVEA_LOSSES),
        ("ttt", "shift", ("method.ttt.every_k=1", "method.ttt.steps=2", "method.ttt.batch_size=8"), DRAC_LOSSES),
    ],
)
def test_each_augmentation_trains_and_logs_its_consistency_terms(tmp_path, monkeypatch, method, augment, extra, terms):
    monkeypatch.setattr(compiled, "inductor_compiler_missing", lambda: "not what this test checks")  # eager encoder
    rows = train(tiny_cfg(method, f"method.augment={augment}", *extra), tmp_path)
    assert [row["iteration"] for row in rows] == [1, 2]
    values = logged_terms(rows, terms)
    assert any(value != 0 for value in values), "the augmented view differs from the clean one"
    header = RunDir(tmp_path).metrics.read_text().splitlines()[0].split(",")
    assert set(terms) <= set(header)


def test_the_paper_consistency_is_svea_for_overlay_and_drac_otherwise():
    settings = tiny_cfg("mvp").method.augmentation
    assert settings.consistency == "paper"
    assert [settings.consistency_for(kind) for kind in ("shift", "color_jitter", "random_conv", "overlay")] == [
        "drac",
        "drac",
        "drac",
        "svea",
    ]


class CountingAugmentation:
    def __init__(self, augmentation):
        self.augmentation, self.calls = augmentation, 0

    def __call__(self, pixels, generator=None):
        self.calls += 1
        return self.augmentation(pixels, generator)


def test_collection_adds_an_augmented_feature_and_evaluation_sees_the_raw_frames(monkeypatch):
    counting = {}

    def counted(cfg):
        counting["augmentation"] = CountingAugmentation(real(cfg))
        return counting["augmentation"]

    real = ppo_module.augmentation_from_config
    monkeypatch.setattr(ppo_module, "augmentation_from_config", counted)
    cfg = tiny_cfg("mvp", "method.augment=random_conv", "eval.every=1", "eval.episodes=2")
    t = ppo_module.build_training(cfg, torch.device("cpu"), fresh=True)
    try:
        batch = next(iter(t.collector))
        augmentation = counting["augmentation"]
        assert augmentation.calls > 0
        extractor = t.policy.feature_extractor.module
        clean = extractor(batch["pixels"].reshape(-1, *batch["pixels"].shape[-3:]))
        assert torch.equal(batch["image_feature"].reshape(clean.shape), clean)  # the actor acts on the clean frame
        assert not torch.allclose(batch[AUGMENTED_FEATURE_KEY].reshape(clean.shape), clean)
        augmentation.calls = 0
        seen = []
        original = extractor.forward
        monkeypatch.setattr(extractor, "forward", lambda pixels: seen.append(pixels.clone()) or original(pixels))
        ppo_module.evaluate_policy(t.eval_env, t.policy.rollout_policy, episodes=2, start=t.eval_start)
        assert augmentation.calls == 0 and seen
        t.eval_env.base_env.set_state(t.eval_start)
        first = t.eval_env.reset()["pixels"]
        assert torch.equal(seen[0], first)  # the evaluation env's own frame, unaugmented
    finally:
        t.close()


def test_scratch_conv_is_the_lfs_convnet_cut_to_the_frame():
    assert conv_sizes(224, (7, 5, 3, 3, 3, 3), 2, 2) == [7, 5, 3, 3, 3, 3]
    assert conv_sizes(64, (7, 5, 3, 3, 3, 3), 2, 2) == [7, 5, 3, 3]
    net = ScratchConvNet(64)
    assert net.map_size == 2 and net.out_dim == 32 * 2 * 2
    assert net(torch.zeros(2, 5, 3, 64, 64, dtype=torch.uint8)).shape == (2, 5, 128)  # GAE's [N, T] batches
    with pytest.raises(ValueError, match="image_size=8: no convolution"):
        ScratchConvNet(8)


def test_ppo_gradients_reach_the_convnet_weights():
    cfg = tiny_cfg("scratch_conv")
    t = ppo_module.build_training(cfg, torch.device("cpu"), fresh=True)
    try:
        convnets = [m for m in t.policy.actor.modules() if isinstance(m, ScratchConvNet)]
        assert len(convnets) == 1 and t.policy.feature_extractor is None and t.mae is None
        weights = [p for p in convnets[0].parameters() if p.ndim == 4]
        in_optimizer = {id(p) for group in t.optimizer.param_groups for p in group["params"]}
        assert all(id(p) in in_optimizer for p in weights)
        batch = ppo_module.compute_advantages(next(iter(t.collector)), t.gae, None, timeout_is_terminal=True)
        losses = t.loss_module(batch.reshape(-1))
        (losses["loss_objective"] + losses["loss_critic"]).backward()
        assert all(p.grad is not None and p.grad.abs().sum() > 0 for p in weights)
        t.optimizer.zero_grad(set_to_none=True)
        losses = t.loss_module(batch.reshape(-1))
        losses["loss_consistency_value"].backward()  # the shifted view's value, regressed to the clean one
        assert all(p.grad is not None and p.grad.abs().sum() > 0 for p in weights)
    finally:
        t.close()


def test_scratch_conv_trains_end_to_end(tmp_path):
    before = ScratchConvNet(32).state_dict()  # the same shapes as the run's; its init is random
    rows = train(tiny_cfg("scratch_conv"), tmp_path)
    assert [row["iteration"] for row in rows] == [1, 2]
    logged_terms(rows, DRAC_LOSSES)
    actor = RunDir(tmp_path).load_checkpoint()["actor"]
    conv = [key for key in actor if key.endswith("net.0.weight")]
    assert conv and actor[conv[0]].shape == before["net.0.weight"].shape


@pytest.mark.parametrize(
    ("method", "overrides", "message"),
    [
        ("oracle", ("method.augment=shift",), "method.pixels=false: method.augment needs pixels"),
        ("mvp", ("method.augment=blur",), "method.augment='blur': expected one of none, shift"),
        ("mvp", ("method.augmentation.hue=0.8",), r"method.augmentation.hue=0.8: expected a number in \[0, 0.5\]"),
        ("scratch_conv", ("scale.image_size=8",), "method.convnet: no convolution of kernels"),
    ],
)
def test_bad_augmentation_and_convnet_settings_are_refused(method, overrides, message):
    with pytest.raises(ConfigError, match=message):
        tiny_cfg(method, *overrides)
