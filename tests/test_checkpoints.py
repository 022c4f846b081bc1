"""Checkpoint formats (official MAE, MAE-Lite, MVP), strictness, pos-embed resizing, saving, errors."""

import os

import pytest
import torch

from ttt_mc.models import (
    CheckpointError,
    build_encoder,
    build_encoder_with_info,
    build_mae,
    build_mae_with_info,
    save_mae_checkpoint,
)
from ttt_mc.models.checkpoints import BUILTIN_PATH, resize_pos_embed
from ttt_mc.models.mae import sincos_pos_embed

TINY = dict(embed_dim=32, depth=2, num_heads=2, decoder_embed_dim=16, decoder_depth=1, decoder_num_heads=2)
PATCH = 8
IMG = 32


def tiny_mae(img_size=IMG, seed=0, **overrides):
    torch.manual_seed(seed)
    return build_mae("vit_tiny", img_size=img_size, patch_size=PATCH, **{**TINY, **overrides})


def encoder_keys(state):
    return {k: v for k, v in state.items() if not k.startswith(("decoder_", "mask_token"))}


def write(tmp_path, name, model_state, **extra):
    path = tmp_path / name
    torch.save({"model": model_state, **extra}, path)
    return path


def assert_same_weights(a, b):
    sa, sb = a.state_dict(), b.state_dict()
    assert sa.keys() == sb.keys()
    for key in sa:
        assert torch.equal(sa[key], sb[key]), key


def test_official_full_checkpoint_loads_encoder_and_decoder(tmp_path):
    source = tiny_mae(seed=1)
    path = write(tmp_path, "mae_pretrain_vit_tiny_full.pth", source.state_dict(), epoch=3)
    loaded, info = build_mae_with_info("vit_tiny", path, img_size=IMG, patch_size=PATCH, **TINY)
    assert_same_weights(loaded, source)
    assert info.format == "mae" and info.has_decoder
    assert not hasattr(loaded, "checkpoint_info"), "metadata is returned, not attached to the module"


def test_encoder_only_checkpoint_into_encoder_and_into_mae(tmp_path):
    source = tiny_mae(seed=1)
    path = write(tmp_path, "mae_pretrain_vit_tiny.pth", encoder_keys(source.state_dict()))
    encoder = build_encoder("vit_tiny", path, img_size=IMG, patch_size=PATCH, **TINY)
    assert_same_weights(encoder, source.encoder)
    with pytest.warns(UserWarning, match="no decoder weights.*warmup_decoder"):
        mae, info = build_mae_with_info("vit_tiny", path, img_size=IMG, patch_size=PATCH, **TINY)
    assert not info.has_decoder
    assert_same_weights(mae.encoder, source.encoder)


def test_full_checkpoint_into_encoder_ignores_decoder(tmp_path):
    source = tiny_mae(seed=1)
    path = write(tmp_path, "full.pth", source.state_dict())
    encoder, info = build_encoder_with_info("vit_tiny", path, img_size=IMG, patch_size=PATCH, **TINY)
    assert_same_weights(encoder, source.encoder)
    assert "decoder_pred.weight" in info.ignored_keys


@pytest.mark.parametrize("prefix", ["model.", "module.model."])
def test_mae_lite_prefixes(tmp_path, prefix):
    source = tiny_mae(seed=2)
    state = {prefix + k: v for k, v in source.state_dict().items()}
    path = write(tmp_path, "mae_tiny_400e.pth.tar", state, start_epoch=400)
    loaded, info = build_mae_with_info("vit_tiny", path, img_size=IMG, patch_size=PATCH, **TINY)
    assert_same_weights(loaded, source)
    assert info.format == "mae-lite"


def test_mvp_checkpoint_ignores_head_and_fc_norm(tmp_path):
    source = tiny_mae(seed=3)
    state = encoder_keys(source.state_dict())
    state.update({"head.weight": torch.zeros(10, 32), "head.bias": torch.zeros(10), "fc_norm.weight": torch.ones(32)})
    path = write(tmp_path, "mae_pretrain_hoi_vit_small.pth", state)
    encoder, info = build_encoder_with_info("vit_tiny", path, img_size=IMG, patch_size=PATCH, **TINY)
    assert_same_weights(encoder, source.encoder)
    assert info.format == "timm/mvp" and info.ignored_keys == ["fc_norm.weight", "head.bias", "head.weight"]


def test_key_mismatch_lists_missing_and_unexpected(tmp_path):
    state = tiny_mae(seed=4).state_dict()
    del state["norm.weight"]
    state["blocks.0.attn.extra"] = torch.zeros(1)
    path = write(tmp_path, "bad.pth", state)
    with pytest.raises(CheckpointError, match=r"bad\.pth.*missing keys: \['norm\.weight'\].*blocks\.0\.attn\.extra"):
        build_mae("vit_tiny", path, img_size=IMG, patch_size=PATCH, **TINY)
    with pytest.warns(UserWarning, match=r"missing keys: \['norm\.weight'\].*blocks\.0\.attn\.extra"):
        loaded = build_mae("vit_tiny", path, strict=False, img_size=IMG, patch_size=PATCH, **TINY)
    assert torch.equal(loaded.encoder.blocks[0].attn.qkv.weight, state["blocks.0.attn.qkv.weight"])


def test_partial_decoder_is_a_mismatch(tmp_path):
    state = tiny_mae(seed=4).state_dict()
    del state["decoder_pred.weight"]
    path = write(tmp_path, "partial.pth", state)
    with pytest.raises(CheckpointError, match="decoder_pred.weight"):
        build_mae("vit_tiny", path, img_size=IMG, patch_size=PATCH, **TINY)


def test_architecture_mismatches_name_file_and_numbers(tmp_path):
    path = write(tmp_path, "wide.pth", tiny_mae(embed_dim=48).state_dict())
    with pytest.raises(CheckpointError, match=r"wide\.pth: width 48 does not match vit_tiny's 32"):
        build_mae("vit_tiny", path, img_size=IMG, patch_size=PATCH, **TINY)
    path = write(tmp_path, "deep.pth", tiny_mae(depth=3).state_dict())
    with pytest.raises(CheckpointError, match=r"deep\.pth: 3 encoder blocks do not match vit_tiny's 2"):
        build_encoder("vit_tiny", path, img_size=IMG, patch_size=PATCH, **TINY)


def test_unreadable_files_are_named(tmp_path):
    garbage = tmp_path / "garbage.pth"
    garbage.write_bytes(b"this is not a checkpoint")
    with pytest.raises(CheckpointError, match=r"garbage\.pth: not a torch checkpoint"):
        build_encoder("vit_tiny", garbage)
    truncated = tmp_path / "truncated.pth"
    torch.save({"model": tiny_mae().state_dict()}, truncated)
    truncated.write_bytes(truncated.read_bytes()[:1000])
    with pytest.raises(CheckpointError, match=r"truncated\.pth: not a torch checkpoint"):
        build_encoder("vit_tiny", truncated)
    with pytest.raises(CheckpointError, match=r"not found: .*missing\.pth"):
        build_encoder("vit_tiny", tmp_path / "missing.pth")
    no_model = tmp_path / "weights_only.pth"
    torch.save({"state_dict": {}}, no_model)
    with pytest.raises(CheckpointError, match=r"weights_only\.pth: no 'model' entry"):
        build_encoder("vit_tiny", no_model)


def test_sincos_pos_embed_resized_to_the_same_places(tmp_path):
    """8x8 -> 4x4: each new token's embedding is most similar to an old token of the patch it covers."""
    path = write(tmp_path, "grid8.pth", tiny_mae(img_size=64).state_dict())
    loaded, info = build_mae_with_info("vit_tiny", path, img_size=IMG, patch_size=PATCH, **TINY)
    assert info.resized == {"pos_embed": (8, 4), "decoder_pos_embed": (8, 4)}
    new, old = loaded.encoder.pos_embed[0, 1:], sincos_pos_embed(32, 8)[1:]
    assert new.shape == (16, 32)
    nearest = (torch.nn.functional.normalize(new, dim=1) @ torch.nn.functional.normalize(old, dim=1).T).argmax(1)
    for token, match in enumerate(nearest.tolist()):
        row, col = divmod(token, 4)
        assert divmod(match, 8)[0] in (2 * row, 2 * row + 1) and divmod(match, 8)[1] in (2 * col, 2 * col + 1)


def test_learned_pos_embed_resized_bicubically_keeping_cls():
    """A ramp embedding (channel 0 = column, channel 1 = row) stays a ramp with the same orientation."""
    grid, dim = 8, 8
    rows, cols = torch.meshgrid(
        torch.arange(grid, dtype=torch.float32), torch.arange(grid, dtype=torch.float32), indexing="ij"
    )
    pos = torch.zeros(1, 1 + grid * grid, dim)
    pos[0, 0] = 7.0
    pos[0, 1:, 0], pos[0, 1:, 1] = cols.flatten(), rows.flatten()
    out = resize_pos_embed(pos, 4)
    assert out.shape == (1, 17, dim) and torch.all(out[0, 0] == 7.0)
    col_channel = out[0, 1:, 0].reshape(4, 4)
    row_channel = out[0, 1:, 1].reshape(4, 4)
    # interior samples of align_corners=False at scale 2 sit at old coordinates 2i + 0.5
    torch.testing.assert_close(col_channel[:, 1:3], torch.tensor([2.5, 4.5]).expand(4, 2), rtol=0, atol=1e-4)
    torch.testing.assert_close(row_channel[1:3, :], torch.tensor([[2.5], [4.5]]).expand(2, 4), rtol=0, atol=1e-4)


def test_save_is_atomic_exact_and_optionally_half(tmp_path):
    mae = tiny_mae(seed=5)
    path = save_mae_checkpoint(tmp_path / "sub" / "ckpt.pth", mae, step=7)
    assert sorted(os.listdir(path.parent)) == ["ckpt.pth"]
    ckpt = torch.load(path, weights_only=True)
    assert ckpt["step"] == 7 and "blocks.0.norm1.weight" in ckpt["model"]
    assert_same_weights(build_mae("vit_tiny", path, img_size=IMG, patch_size=PATCH, **TINY), mae)
    half = save_mae_checkpoint(tmp_path / "half.pth", mae, dtype=torch.float16)
    assert torch.load(half, weights_only=True)["model"]["cls_token"].dtype == torch.float16
    assert half.stat().st_size < 0.7 * path.stat().st_size
    reloaded = build_mae("vit_tiny", half, img_size=IMG, patch_size=PATCH, **TINY)
    torch.testing.assert_close(reloaded.encoder.cls_token, mae.encoder.cls_token, rtol=1e-3, atol=1e-3)


def test_builtin_checkpoint_loads_and_is_small():
    assert BUILTIN_PATH.is_file() and BUILTIN_PATH.stat().st_size <= 12e6
    assert build_mae_with_info("vit_tiny", "builtin", img_size=64)[1].has_decoder
    _, info = build_encoder_with_info("vit_tiny", "builtin", img_size=224)  # pos-embed resized from 4x4
    assert info.resized == {"pos_embed": (4, 14)}
    assert build_mae_with_info("vit_tiny", None)[1] is None
    with pytest.raises(CheckpointError, match="only for vit_tiny"):
        build_encoder("vit_small", "builtin")


class Opaque:
    """A class the tensors-only unpickler must refuse."""


def test_checkpoint_with_arbitrary_objects_is_refused(tmp_path):
    path = tmp_path / "pickled.pth"
    torch.save({"model": {}, "callback": Opaque()}, path)
    with pytest.raises(CheckpointError, match=r"pickled\.pth: holds a .*Opaque object"):
        build_encoder("vit_tiny", path)
