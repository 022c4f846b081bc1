"""Policy building blocks: cached features, MVP's std quirk, init gains, frozen-encoder separation."""

import math

import pytest
import torch

from ttt_mc.models import build_encoder, encoder_autocast, normalize_pixels
from ttt_mc.models.policy import FrozenFeatureExtractor, GaussianActorHead, ImageProjector, JointEmbedder, mlp
from ttt_mc.models.precision import bf16_supported


def tiny_encoder():
    torch.manual_seed(0)
    return build_encoder("vit_tiny", img_size=32, depth=2, embed_dim=32, num_heads=2)


def test_feature_extractor_caches_the_pre_norm_cls_without_gradients():
    encoder = tiny_encoder()
    pixels = torch.randint(0, 256, (3, 3, 32, 32), dtype=torch.uint8)
    features = FrozenFeatureExtractor(encoder, autocast=False)(pixels)
    assert features.shape == (3, 32) and not features.requires_grad
    expected = encoder.forward_features(normalize_pixels(pixels))
    torch.testing.assert_close(features, expected.detach())
    # after the final norm it is exactly what build_encoder's forward returns
    torch.testing.assert_close(encoder.norm(features), encoder(normalize_pixels(pixels)).detach())


def test_the_patch_grid_feature_is_the_pre_norm_patch_tokens_in_grid_order_after_the_cls_token():
    encoder = tiny_encoder()
    pixels = torch.randint(0, 256, (3, 3, 32, 32), dtype=torch.uint8)
    patches = FrozenFeatureExtractor(encoder, autocast=False, feature="patch_grid")(pixels)
    cls = FrozenFeatureExtractor(encoder, autocast=False)(pixels)
    tokens = encoder.forward_tokens(normalize_pixels(pixels)).detach()
    assert patches.shape == (3, encoder.num_patches, 32)
    assert torch.equal(patches, tokens[:, 1:]) and torch.equal(cls, tokens[:, 0])
    with pytest.raises(ValueError, match=r"feature='mean': expected one of \('cls', 'patch_grid'\)"):
        FrozenFeatureExtractor(encoder, feature="mean")


def test_a_patch_grid_projector_norms_each_token_and_reads_them_side_by_side():
    encoder = tiny_encoder()
    projector = ImageProjector(encoder.norm, embed_dim=8, num_tokens=4)
    tokens = torch.randn(2, 5, 4, 32)  # (envs, steps, patches, width)
    out = projector(tokens)
    assert out.shape == (2, 5, 8)
    flat = torch.stack([encoder.norm(tokens[..., i, :]) for i in range(4)], dim=-2).flatten(-2)
    torch.testing.assert_close(out, projector.proj(flat))


@pytest.mark.skipif(not bf16_supported("cpu"), reason="no fast bf16 on this CPU: autocast stays off")
def test_bf16_autocast_features_stay_close_to_fp32():
    encoder = tiny_encoder()
    pixels = torch.randint(0, 256, (4, 3, 32, 32), dtype=torch.uint8)
    fp32 = FrozenFeatureExtractor(encoder, autocast=False)(pixels)
    mixed = FrozenFeatureExtractor(encoder, autocast=True)(pixels)
    assert mixed.dtype == torch.float32
    assert not torch.equal(mixed, fp32), "autocast ran the encoder in bf16"
    assert (mixed - fp32).abs().max() < 0.1 * fp32.abs().max()


@pytest.mark.skipif(not bf16_supported("cpu"), reason="no fast bf16 on this CPU: autocast stays off")
def test_bf16_weight_copy_gives_the_plain_autocast_features_and_follows_encoder_updates():
    encoder = tiny_encoder()
    extractor = FrozenFeatureExtractor(encoder, autocast=True)
    pixels = torch.randint(0, 256, (4, 3, 32, 32), dtype=torch.uint8)

    def plain_autocast() -> torch.Tensor:
        with torch.no_grad(), encoder_autocast("cpu"):
            return encoder.forward_features(normalize_pixels(pixels)).float()

    before = extractor(pixels)
    assert torch.equal(before, plain_autocast())
    assert set(extractor.state_dict()) == {f"encoder.{key}" for key in encoder.state_dict()}
    optimizer = torch.optim.SGD(encoder.parameters(), lr=0.1)  # a TTT step changes the encoder in place
    encoder(normalize_pixels(pixels)).square().sum().backward()
    optimizer.step()
    after = extractor(pixels)
    assert not torch.equal(after, before)
    assert torch.equal(after, plain_autocast())
    encoder.load_state_dict(tiny_encoder().state_dict())  # so does loading a checkpoint
    assert torch.equal(extractor(pixels), before)


def test_projector_norm_is_a_trainable_copy_not_the_encoder_norm():
    encoder = tiny_encoder()
    projector = ImageProjector(encoder.norm, embed_dim=8)
    before = encoder.norm.weight.detach().clone()
    projector(torch.randn(5, 32)).sum().backward()
    with torch.no_grad():
        projector.norm.weight.add_(1.0)
    assert projector.norm.weight.grad is not None
    torch.testing.assert_close(encoder.norm.weight.detach(), before)
    assert encoder.norm.weight.grad is None


def test_gaussian_head_reproduces_mvp_variance_as_scale():
    head = GaussianActorHead(in_dim=6, action_dim=3, hidden_sizes=[16, 8], init_log_std=0.3)
    loc, scale = head(torch.randn(4, 6))
    assert loc.shape == scale.shape == (4, 3)
    torch.testing.assert_close(scale, torch.full((4, 3), math.exp(0.6)))


def test_mlp_orthogonal_init_gains():
    net = mlp(64, [32, 16], 4, output_gain=0.01)
    linears = [m for m in net if isinstance(m, torch.nn.Linear)]
    assert [m.out_features for m in linears] == [32, 16, 4]
    hidden = linears[0].weight
    torch.testing.assert_close(hidden @ hidden.T, 2.0 * torch.eye(32), atol=1e-4, rtol=0)
    out = linears[-1].weight
    torch.testing.assert_close(out @ out.T, 1e-4 * torch.eye(4), atol=1e-7, rtol=0)
    assert isinstance(net[1], torch.nn.SELU)


def test_joint_embedder_is_linear():
    embedder = JointEmbedder(18, 8)
    x = torch.randn(2, 18)
    torch.testing.assert_close(embedder(2 * x) - embedder(x), embedder(x) - embedder(torch.zeros(2, 18)))
