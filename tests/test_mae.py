"""ViT encoder and MAE: shapes, masking, loss, position embeddings, naming, precision."""

import math

import pytest
import torch

from ttt_mc.models import (
    IMAGENET_MEAN,
    IMAGENET_STD,
    MaskedAutoencoderViT,
    ViTEncoder,
    build_encoder,
    build_mae,
    denormalize_pixels,
    encoder_autocast,
    normalize_pixels,
)
from ttt_mc.models.mae import sincos_pos_embed
from ttt_mc.models.precision import bf16_supported

TINY = dict(embed_dim=32, depth=2, num_heads=2, decoder_embed_dim=16, decoder_depth=1, decoder_num_heads=2)
PATCH = 8
IMG = 32  # 4 x 4 = 16 patches


@pytest.fixture
def mae() -> MaskedAutoencoderViT:
    torch.manual_seed(0)
    return build_mae("vit_tiny", img_size=IMG, patch_size=PATCH, **TINY)


def test_patchify_round_trip_and_layout(mae):
    imgs = torch.randn(2, 3, IMG, IMG)
    patches = mae.patchify(imgs)
    assert patches.shape == (2, 16, PATCH * PATCH * 3)
    torch.testing.assert_close(mae.unpatchify(patches), imgs, rtol=0, atol=0)
    # patch 1 is row 0, column 1; inside a patch the order is (row, column, channel)
    expected = imgs[0, :, :PATCH, PATCH : 2 * PATCH].permute(1, 2, 0).reshape(-1)
    torch.testing.assert_close(patches[0, 1], expected, rtol=0, atol=0)


@pytest.mark.parametrize("ratio", [0.0, 0.5, 0.7, 0.75])
def test_random_masking_keeps_int_l_times_one_minus_r(mae, ratio):
    x = torch.randn(3, 16, 5)
    kept, mask, ids_restore = mae.random_masking(x, ratio)
    keep = int(16 * (1 - ratio))
    assert kept.shape == (3, keep, 5)
    assert mask.sum(1).tolist() == [16 - keep] * 3
    for row in range(3):  # the kept tokens are exactly the unmasked ones
        visible = x[row][mask[row] == 0]
        assert sorted(map(tuple, visible.tolist())) == sorted(map(tuple, kept[row].tolist()))
    assert sorted(ids_restore[0].tolist()) == list(range(16))


def test_masking_differs_per_sample(mae):
    _, mask, _ = mae.random_masking(torch.randn(8, 16, 4), 0.75)
    assert len({tuple(m.tolist()) for m in mask}) > 1


def test_random_masking_rejects_bad_ratio(mae):
    with pytest.raises(ValueError, match="mask_ratio"):
        mae.random_masking(torch.randn(1, 16, 4), 1.0)


def test_loss_counts_only_masked_patches(mae):
    imgs = torch.randn(2, 3, IMG, IMG)
    pred = torch.randn(2, 16, PATCH * PATCH * 3)
    _, mask, _ = mae.random_masking(torch.randn(2, 16, 1), 0.75)
    loss = mae.forward_loss(imgs, pred, mask)
    visible = mask.bool().logical_not().unsqueeze(-1)
    changed_visible = torch.where(visible, pred + 10.0, pred)
    assert mae.forward_loss(imgs, changed_visible, mask) == loss
    changed_masked = torch.where(visible, pred, pred + 10.0)
    assert mae.forward_loss(imgs, changed_masked, mask) > loss + 50


def test_norm_pix_target_gives_zero_loss(mae):
    imgs = torch.rand(2, 3, IMG, IMG)
    target = mae.patchify(imgs)
    target = (target - target.mean(-1, keepdim=True)) / (target.var(-1, keepdim=True) + 1e-6).sqrt()
    mask = torch.ones(2, 16)
    assert mae.forward_loss(imgs, target, mask).item() < 1e-10
    assert mae.forward_loss(imgs, mae.patchify(imgs), mask).item() > 0.1  # raw pixels are not the target


def test_forward_shapes_and_gradients(mae):
    loss, pred, mask = mae(torch.randn(2, 3, IMG, IMG))
    assert pred.shape == (2, 16, PATCH * PATCH * 3) and mask.shape == (2, 16)
    loss.backward()
    assert mae.encoder.blocks[0].attn.qkv.weight.grad is not None
    assert mae.decoder_pred.weight.grad is not None
    assert mae.encoder.pos_embed.grad is None and not mae.encoder.pos_embed.requires_grad


def test_masked_path_matches_plain_encoder_without_masking(mae):
    """With nothing masked, the shuffled MAE path gives the same cls feature as the policy path."""
    imgs = torch.randn(2, 3, IMG, IMG)
    latent, _, _ = mae.forward_encoder(imgs, 0.0)
    torch.testing.assert_close(latent[:, 0], mae.encoder(imgs), rtol=1e-4, atol=1e-5)


def test_encoder_features_are_cls_before_norm(mae):
    enc = mae.encoder
    imgs = torch.randn(2, 3, IMG, IMG)
    feats = enc.forward_features(imgs)
    assert feats.shape == (2, enc.embed_dim)
    torch.testing.assert_close(enc(imgs), enc.norm(feats))
    assert (enc.embed_dim, enc.patch_size, enc.img_size) == (32, PATCH, IMG)


def test_encoder_rejects_wrong_image_size(mae):
    with pytest.raises(ValueError, match=r"\(N, 3, 32, 32\)"):
        mae.encoder(torch.randn(1, 3, 64, 64))


def test_state_dict_uses_official_flat_names(mae):
    keys = list(mae.state_dict())
    for key in [
        "cls_token",
        "pos_embed",
        "patch_embed.proj.weight",
        "blocks.1.attn.qkv.bias",
        "norm.weight",
        "mask_token",
        "decoder_pos_embed",
        "decoder_blocks.0.mlp.fc2.weight",
        "decoder_pred.bias",
    ]:
        assert key in keys
    assert not any(k.startswith("encoder.") for k in keys)
    other = build_mae("vit_tiny", img_size=IMG, patch_size=PATCH, **TINY)
    other.load_state_dict(mae.state_dict())
    for (name, a), b in zip(mae.named_parameters(), other.parameters(), strict=True):
        assert torch.equal(a, b), name


def test_decoder_parameters_are_everything_but_the_encoder(mae):
    decoder = {id(p) for p in mae.decoder_parameters()}
    encoder = {id(p) for p in mae.encoder.parameters()}
    assert decoder.isdisjoint(encoder)
    assert decoder | encoder == {id(p) for p in mae.parameters()}
    assert id(mae.mask_token) in decoder and id(mae.decoder_pred.weight) in decoder


def test_sincos_layout_matches_mae():
    dim, grid = 16, 3
    pos = sincos_pos_embed(dim, grid)
    assert pos.shape == (1 + grid * grid, dim) and torch.all(pos[0] == 0)
    omega = [1.0 / 10000 ** (k / 4) for k in range(4)]
    row, col = 1, 2  # token 1 + row * grid + col; first half encodes the column, second half the row
    token = pos[1 + row * grid + col]
    torch.testing.assert_close(token[:4], torch.tensor([math.sin(col * w) for w in omega]))
    torch.testing.assert_close(token[4:8], torch.tensor([math.cos(col * w) for w in omega]))
    torch.testing.assert_close(token[8:12], torch.tensor([math.sin(row * w) for w in omega]))


def test_registry_sizes_and_errors():
    enc = build_encoder("vit_small", img_size=32)
    assert isinstance(enc, ViTEncoder) and enc.embed_dim == 384 and len(enc.blocks) == 12
    assert enc.blocks[0].attn.num_heads == 12
    mae = build_mae("vit_tiny", img_size=32)
    assert mae.decoder_embed.out_features == 96 and len(mae.decoder_blocks) == 1
    with pytest.raises(ValueError, match="vit_tiny.*vit_large"):
        build_encoder("vit_huge")
    with pytest.raises(ValueError, match="100.*16"):
        build_encoder("vit_tiny", img_size=100)
    with pytest.raises(ValueError, match="unknown size fields"):
        build_mae("vit_tiny", width=3)


def test_normalize_pixels_uint8_and_float_agree():
    pixels = torch.randint(0, 256, (2, 3, 4, 4), dtype=torch.uint8)
    out = normalize_pixels(pixels)
    torch.testing.assert_close(out, normalize_pixels(pixels.float()))
    white = normalize_pixels(torch.full((1, 3, 1, 1), 255, dtype=torch.uint8)).flatten()
    torch.testing.assert_close(
        white, torch.tensor([(1 - m) / s for m, s in zip(IMAGENET_MEAN, IMAGENET_STD, strict=True)])
    )
    assert torch.equal(denormalize_pixels(out), pixels)


def test_autocast_can_be_disabled_and_loss_stays_fp32(mae):
    with encoder_autocast("cpu", enabled=False):
        assert not torch.is_autocast_enabled("cpu")
    with encoder_autocast("cpu"):
        assert torch.is_autocast_enabled("cpu") == bf16_supported("cpu")
        loss, pred, _ = mae(torch.randn(2, 3, IMG, IMG))
    assert loss.dtype == torch.float32
    assert pred.dtype == (torch.bfloat16 if bf16_supported("cpu") else torch.float32)


@pytest.mark.parametrize(
    ("variable", "cap", "fast"),
    [
        (None, None, True),
        ("ONEDNN_MAX_CPU_ISA", "AVX2", False),
        ("ONEDNN_MAX_CPU_ISA", "avx512_core", False),
        ("DNNL_MAX_CPU_ISA", "AVX2", False),
        ("ONEDNN_MAX_CPU_ISA", "AVX512_CORE_BF16", True),
        ("ONEDNN_MAX_CPU_ISA", "AVX512_CORE_AMX", True),
    ],
)
def test_bf16_autocast_stays_off_where_onednn_is_capped_below_native_bf16(monkeypatch, variable, cap, fast):
    monkeypatch.setattr(torch.cpu, "_is_avx512_bf16_supported", lambda: True)  # as on an AVX512-BF16 CPU
    for name in ("ONEDNN_MAX_CPU_ISA", "DNNL_MAX_CPU_ISA"):
        monkeypatch.delenv(name, raising=False)
    if variable:
        monkeypatch.setenv(variable, cap)
    assert bf16_supported("cpu") == fast
    with encoder_autocast("cpu"):
        assert torch.is_autocast_enabled("cpu") == fast
