"""Feature alignment (``adapt=align``): training leaves its features' moments, re-colouring maps a shifted batch
onto them, the gradient variant lowers TTT++'s loss on the LayerNorms alone, and evaluation finds or computes them."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
from test_evaluation_cli import main

from ttt_mc.align import DeploymentAlignment, FeatureMoments, FeatureWindow, NormAlignment, Recolor, alignment_loss
from ttt_mc.align.gradient import norm_parameter_names
from ttt_mc.assembly.run_dir import MOMENTS_FILE, RunDir, read_feature_moments
from ttt_mc.models import build_mae
from ttt_mc.models.policy import FrozenFeatureExtractor
from ttt_mc.ttt import TTTSettings

D = 8


def gaussian(n: int, seed: int, scale: float = 1.0, shift: float = 0.0) -> torch.Tensor:
    generator = torch.Generator().manual_seed(seed)
    mixing = torch.randn(D, D, generator=generator, dtype=torch.float64)
    return (torch.randn(n, D, generator=generator, dtype=torch.float64) @ mixing) * scale + shift


def tiny_mae(seed=0):
    torch.manual_seed(seed)
    size = {"depth": 2, "embed_dim": 32, "num_heads": 2, "decoder_embed_dim": 16, "decoder_num_heads": 2}
    return build_mae("vit_tiny", img_size=32, **size)


def frames(n: int, seed: int, dim: float = 1.0) -> torch.Tensor:
    pixels = torch.randint(0, 256, (n, 3, 32, 32), generator=torch.Generator().manual_seed(seed))
    return (pixels * dim).to(torch.uint8)


def test_the_feature_window_keeps_the_last_frames_newest_last():
    window = FeatureWindow(5)
    window.extend(torch.arange(6.0).reshape(3, 2))
    window.extend(torch.arange(6.0, 12.0).reshape(3, 2))
    assert torch.equal(window.features(), torch.arange(2.0, 12.0).reshape(5, 2))
    moments = window.moments()
    assert moments.frames == 5 and torch.allclose(moments.cov, torch.cov(window.features().double().T))


def test_recolor_maps_a_shifted_batch_onto_the_train_moments():
    train = FeatureMoments.of(gaussian(500, seed=0))
    shifted = gaussian(300, seed=1, scale=0.3, shift=4.0)
    recolor = Recolor(train, prior_frames=0)
    assert torch.equal(recolor(shifted), shifted), "no frames observed: the identity"
    recolor.observe(shifted[:100])
    recolor.observe(shifted[100:])
    mapped = FeatureMoments.of(recolor(shifted))
    assert torch.allclose(mapped.mean, train.mean, atol=1e-8) and torch.allclose(mapped.cov, train.cov, atol=1e-8)
    assert not torch.allclose(FeatureMoments.of(shifted).mean, train.mean, atol=0.5)


def test_the_diagonal_recolor_matches_each_features_mean_and_variance_and_keeps_its_correlations():
    train = FeatureMoments.of(gaussian(500, seed=0))
    shifted = gaussian(300, seed=1, scale=0.3, shift=4.0)
    recolor = Recolor(train, prior_frames=0, diagonal=True)
    recolor.observe(shifted)
    mapped = FeatureMoments.of(recolor(shifted))
    assert torch.allclose(mapped.mean, train.mean, atol=1e-8)
    assert torch.allclose(mapped.cov.diagonal(), train.cov.diagonal(), atol=1e-8)

    def correlation(cov):
        std = cov.diagonal().sqrt()
        return cov / torch.outer(std, std)

    assert torch.allclose(correlation(mapped.cov), correlation(FeatureMoments.of(shifted).cov), atol=1e-8)
    assert not torch.allclose(mapped.cov, train.cov, atol=1e-2), "the off-diagonal moments are not matched"


def test_recolor_shrinks_its_first_estimates_toward_the_train_moments():
    train = FeatureMoments.of(gaussian(500, seed=0))
    shifted = gaussian(4, seed=1, shift=3.0)
    recolor = Recolor(train, prior_frames=12)
    recolor.observe(shifted)
    mean, cov = recolor.test_moments()
    assert torch.allclose(mean, (shifted.sum(0) + 12 * train.mean) / 16)
    centred = shifted - shifted.mean(0)
    assert torch.allclose(cov, (centred.T @ centred + 12 * train.cov) / 15)


def test_the_gradient_variant_lowers_the_alignment_loss_on_the_layernorms_only():
    mae = tiny_mae()
    encoder = mae.encoder
    with torch.no_grad():
        target = FeatureMoments.of(encoder.forward_features(frames(64, seed=0) / 255.0))
    shifted = frames(64, seed=1, dim=0.4)
    before = {name: p.detach().clone() for name, p in encoder.named_parameters()}
    alignment = NormAlignment(encoder, target, TTTSettings.paper(optimizer="adam", lr=1e-2), queue=32, autocast=False)

    def loss() -> float:
        with torch.no_grad():
            from ttt_mc.models.mae import normalize_pixels

            return alignment_loss(encoder.forward_features(normalize_pixels(shifted)), target).item()

    start = loss()
    for step in range(20):
        alignment.step(shifted[(step % 4) * 16 : (step % 4 + 1) * 16])
    assert loss() < 0.7 * start
    changed = {name for name, p in encoder.named_parameters() if not torch.equal(before[name], p)}
    assert changed and changed <= set(norm_parameter_names(encoder))
    assert all(".norm" in name and not name.startswith("norm.") for name in changed), "block norms, not the final"
    assert len(alignment.queue) == 32


@pytest.mark.parametrize("variant", ["recolor", "recolor_diagonal"])
def test_deployment_recolors_what_the_extractor_hands_the_policy_and_resets_per_round(variant):
    mae = tiny_mae()
    extractor = FrozenFeatureExtractor(mae.encoder, autocast=False)
    plain, shifted = frames(40, seed=0), frames(40, seed=1, dim=0.4)
    target = FeatureMoments.of(extractor(plain))
    settings = TTTSettings.paper(align_prior=0)
    adapter = DeploymentAlignment(extractor, target, variant, 40, every=1, window=8, settings=settings)
    raw = extractor(shifted)
    adapter.observe({"pixels": shifted})
    aligned = FeatureMoments.of(extractor(shifted))
    assert torch.allclose(aligned.mean, target.mean, atol=1e-4), "the hook re-colours the extractor's output"
    assert adapter.losses and adapter.losses[0] > 0
    adapter.episode_start(np.arange(40))
    assert torch.allclose(extractor(shifted), raw), "a new round starts from no statistics"
    with pytest.raises(RuntimeError, match="synchronous rounds"):
        adapter.episode_start(np.arange(3))
    adapter.close()
    adapter.observe({"pixels": shifted})
    assert torch.allclose(extractor(shifted), raw), "closed: no hook"


def test_deployment_that_never_resets_carries_its_statistics_over_the_rounds():
    extractor = FrozenFeatureExtractor(tiny_mae().encoder, autocast=False)
    target = FeatureMoments.of(extractor(frames(40, seed=0)))
    shifted = frames(40, seed=1, dim=0.4)
    raw = extractor(shifted)
    settings = TTTSettings.paper(align_prior=0)
    adapter = DeploymentAlignment(extractor, target, "recolor", 40, every=1, window=8, settings=settings, reset="never")
    adapter.observe({"pixels": shifted})
    aligned = extractor(shifted)
    adapter.episode_start(np.arange(3))  # not a synchronous round, and no matter: nothing is reset
    assert torch.equal(extractor(shifted), aligned) and not torch.allclose(aligned, raw)
    adapter.close()
    with pytest.raises(ValueError, match=r"reset='episode': expected one of round, never"):
        DeploymentAlignment(extractor, target, "recolor", 40, every=1, window=8, settings=settings, reset="episode")


def test_deployment_gradient_restores_the_trained_encoder_each_round():
    mae = tiny_mae()
    extractor = FrozenFeatureExtractor(mae.encoder, autocast=False)
    target = FeatureMoments.of(extractor(frames(40, seed=0)))
    trained = {k: v.clone() for k, v in mae.encoder.state_dict().items()}
    settings = TTTSettings.paper(optimizer="adam", lr=1e-2, steps=2, batch_size=8, align_queue=16)
    adapter = DeploymentAlignment(extractor, target, "gradient", 4, every=2, window=16, settings=settings)
    for seed in range(4):
        adapter.observe({"pixels": frames(4, seed=10 + seed, dim=0.4)})
    assert len(adapter.losses) == 2
    assert any(not torch.equal(trained[k], v) for k, v in mae.encoder.state_dict().items())
    adapter.episode_start(np.arange(4))
    assert all(torch.equal(trained[k], v) for k, v in mae.encoder.state_dict().items())
    assert not adapter.frames and not len(adapter.alignment.queue)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"variant": "whiten"}, "unknown feature alignment 'whiten'"),
        ({"every": 0}, "adapt.every must be a positive int, got 0"),
    ],
)
def test_bad_deployment_values_are_named(kwargs, message):
    extractor = FrozenFeatureExtractor(tiny_mae().encoder, autocast=False)
    target = FeatureMoments.of(extractor(frames(8, seed=0)))
    arguments = {"variant": "recolor", "every": 1, **kwargs}
    with pytest.raises(ValueError, match=message):
        DeploymentAlignment(
            extractor, target, arguments.pop("variant"), 2, window=4, settings=TTTSettings.paper(), **arguments
        )
    wrong = FeatureMoments.of(torch.randn(8, 5))
    with pytest.raises(ValueError, match="5-dimensional"):
        DeploymentAlignment(extractor, wrong, "recolor", 2, every=1, window=4, settings=TTTSettings.paper())


@pytest.fixture(scope="module")
def recorded_run(tmp_path_factory, train_tiny_reach):
    """A tiny MVP run keeping the moments of its last 6 frames, and every feature its extractor computed."""
    calls: list[torch.Tensor] = []
    original = FrozenFeatureExtractor.forward
    patch = pytest.MonkeyPatch()
    patch.setattr(
        FrozenFeatureExtractor, "forward", lambda self, pixels: calls.append(original(self, pixels)) or calls[-1]
    )
    try:
        folder = train_tiny_reach(tmp_path_factory.mktemp("run"), "method=mvp", "feature_moments_frames=6")
    finally:
        patch.undo()
    return folder, calls


def test_training_writes_the_moments_of_its_last_frames(recorded_run):
    folder, calls = recorded_run
    state = read_feature_moments(RunDir(folder).feature_moments)
    moments = FeatureMoments.from_state_dict(state, "run")
    collected = calls[-9:-1]  # the collector's 8 steps of 2 envs; then the last step's next frames, for GAE
    assert all(call.shape == (2, moments.dim) for call in collected)
    expected = FeatureMoments.of(torch.cat(collected[-3:]))  # the last 6 frames: the last three steps
    assert moments.frames == 6
    assert torch.allclose(moments.mean, expected.mean, atol=1e-6) and torch.allclose(
        moments.cov, expected.cov, atol=1e-6
    )


def test_evaluate_align_on_a_run_without_moments_computes_them_and_says_so(recorded_run, capsys):
    folder, _ = recorded_run
    RunDir(folder).feature_moments.unlink()  # as every run folder trained before training wrote them
    quick = ["episodes=2", "num_envs=2", "task.env.episode_length=6", "gif=false", "adapt.moments_episodes=2"]
    assert main([f"run={folder}", *quick, "adapt=align", "task.env.lighting=dim"]) == 0
    printed = capsys.readouterr().out
    assert f"has no {MOMENTS_FILE}" in printed and "computed from 2 plain-scene episodes" in printed
    assert not RunDir(folder).feature_moments.exists(), "the run folder stays as training left it"
    summary = json.loads((folder / "eval" / "episode_length-6_lighting-dim_adapt-align-recolor.json").read_text())
    assert summary["feature_moments"] == str(folder / "eval" / MOMENTS_FILE) and summary["adapt_updates"] == 6
    assert main([f"run={folder}", *quick, "adapt=align", "adapt.align=gradient", "adapt.every=2"]) == 0
    assert "has no" not in capsys.readouterr().out, "the second evaluation reads the moments computed by the first"
    summary = json.loads((folder / "eval" / "episode_length-6_adapt-align-gradient.json").read_text())
    assert summary["adapt_updates"] == 3 and summary["adapt_loss_mean"] > 0
    assert main([f"run={folder}", *quick, "adapt=align", "adapt.align_reset=never"]) == 0
    summary = json.loads((folder / "eval" / "episode_length-6_adapt-align-recolor-reset-never.json").read_text())
    assert summary["adapt"]["align_reset"] == "never" and summary["adapt_updates"] == 6


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (
            ["adapt=align", "adapt.align=whiten"],
            "adapt.align='whiten': expected one of recolor, recolor_diagonal, gradient",
        ),
        (["adapt=align", "adapt.align_prior=-1"], "adapt.align_prior=-1: expected an integer >= 0"),
        (["adapt=align", "adapt.align_queue=0"], "adapt.align_queue=0: expected a positive integer"),
        (["adapt=align", "adapt.moments_episodes=0"], "adapt.moments_episodes=0: expected a positive integer"),
        (["adapt=align", "adapt.align_reset=episode"], "adapt.align_reset='episode': expected one of round, never"),
    ],
)
def test_bad_alignment_values_are_named(recorded_run, capsys, args, message):
    folder, _ = recorded_run
    assert main([f"run={folder}", *args]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
