"""``perf=fast`` computes what ``perf=exact`` does, within float rounding: the encoder's features (cls-only last
block, compiled with frozen or live weights, any batch size), the lean PPO update, and the fall-back to eager
where compiling cannot work. ``tests/test_learning.py`` shows that the fast path learns."""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict

from ttt_mc.models import compiled
from ttt_mc.models.mae import ViTEncoder
from ttt_mc.models.policy import FrozenFeatureExtractor
from ttt_mc.training.ppo import PPO_STATS, ppo_update, sequential_minibatches

FEATURE_ATOL = 1e-4  # features are O(1)-O(10): float32 rounding of other matmul shapes and fused kernels
SMALL_VIT = dict(img_size=32, patch_size=16, embed_dim=48, depth=2, num_heads=4)  # compiles in seconds


def frames(count: int, seed: int = 0) -> torch.Tensor:
    generator = torch.Generator().manual_seed(seed)
    return torch.randint(0, 256, (count, 3, 32, 32), dtype=torch.uint8, generator=generator)


def small_encoder() -> ViTEncoder:
    torch.manual_seed(0)
    return ViTEncoder(**SMALL_VIT).eval()


def test_the_cls_only_last_block_gives_the_cls_feature():
    encoder = small_encoder()
    images = torch.randn(5, 3, 32, 32)
    with torch.no_grad():
        full, cls_only = encoder.forward_features(images), encoder.forward_cls(images)
    assert cls_only.shape == (5, 48)
    torch.testing.assert_close(cls_only, full, atol=1e-5, rtol=1e-5)


@pytest.mark.parametrize("mode", ["frozen", "live"])
def test_compiled_features_match_the_exact_path_at_every_batch_size(mode):
    encoder = small_encoder()
    exact, fast = FrozenFeatureExtractor(encoder, autocast=False), FrozenFeatureExtractor(encoder, False, compile=mode)
    pixels = frames(11)
    first = fast(pixels[:4])  # compiled for batches of 4
    assert fast._runner(pixels.device)[1].fallback is None, "compiled, not fallen back to eager"
    torch.testing.assert_close(first, exact(pixels[:4]), atol=FEATURE_ATOL, rtol=0)
    for count in (1, 3, 4, 9, 11):  # padded and chunked to the compiled size
        torch.testing.assert_close(fast(pixels[:count]), exact(pixels[:count]), atol=FEATURE_ATOL, rtol=0)


def test_the_given_batch_sizes_get_graphs_and_other_sizes_pad_to_them(monkeypatch):
    """The collector's and the evaluation's batches run as they are; an odd batch (the next-step features of
    episode ends) in chunks of the largest, its rest padded to the smallest size that holds it."""
    encoder = small_encoder()
    exact = FrozenFeatureExtractor(encoder, autocast=False)
    fast = FrozenFeatureExtractor(encoder, autocast=False, compile="live", compile_sizes=(8, 3))
    runner = fast._runner(torch.device("cpu"))[1]
    shapes = []
    call = runner._call
    monkeypatch.setattr(runner, "_call", lambda images: shapes.append(len(images)) or call(images))
    pixels = frames(11)
    for count in (8, 3, 11, 2, 5):
        torch.testing.assert_close(fast(pixels[:count]), exact(pixels[:count]), atol=FEATURE_ATOL, rtol=0)
    assert shapes == [8, 3, 8, 3, 3, 8]
    assert runner._built == {8, 3}


@pytest.mark.parametrize("mode", ["frozen", "live"])
def test_compiled_features_follow_a_change_of_the_weights(mode):
    """A TTT step changes the encoder in place: both compiled forwards compute the new features (the frozen graph
    by compiling again, the live one by reading the weights)."""
    encoder = small_encoder()
    exact, fast = FrozenFeatureExtractor(encoder, autocast=False), FrozenFeatureExtractor(encoder, False, compile=mode)
    pixels = frames(4)
    before = fast(pixels)
    with torch.no_grad():
        for parameter in encoder.blocks[0].parameters():
            parameter.add_(0.05 * torch.randn_like(parameter))
    after = fast(pixels)
    assert (after - before).abs().max() > 100 * FEATURE_ATOL, "the features moved with the weights"
    torch.testing.assert_close(after, exact(pixels), atol=FEATURE_ATOL, rtol=0)


def test_no_cpp_compiler_falls_back_to_the_eager_forward_in_one_line(monkeypatch, capsys):
    monkeypatch.setattr(compiled, "inductor_compiler_missing", lambda: "no C++ compiler (test)")
    encoder = small_encoder()
    fast = FrozenFeatureExtractor(encoder, autocast=False, compile="frozen")
    pixels = frames(3)
    features = fast(pixels)
    assert capsys.readouterr().err.strip() == "perf=fast: the encoder runs eager (no C++ compiler (test))"
    eager = FrozenFeatureExtractor(encoder, autocast=False)._features(encoder, False, pixels)
    torch.testing.assert_close(features, eager, atol=FEATURE_ATOL, rtol=0)


def test_a_failing_compile_falls_back_to_the_eager_forward(monkeypatch, capsys):
    def broken_compile(fn, **kwargs):
        def fail(*args):
            raise RuntimeError("kernel build failed\nmore lines")

        return fail

    monkeypatch.setattr(compiled.torch, "compile", broken_compile)
    encoder = small_encoder()
    fast = FrozenFeatureExtractor(encoder, autocast=False, compile="live")
    pixels = frames(6)
    torch.testing.assert_close(fast(pixels[:2]), fast(pixels)[:2])
    err = capsys.readouterr().err.strip()
    assert err == "perf=fast: the encoder runs eager (torch.compile failed: RuntimeError: kernel build failed)"


@pytest.mark.parametrize(
    ("broken", "reason"),
    [
        (lambda features: features * float("nan"), "non-finite features where the eager forward does not"),
        (lambda features: features + 1.0, "features differ from the eager forward's by 1"),
    ],
)
def test_a_graph_whose_first_batch_disagrees_with_eager_falls_back(monkeypatch, capsys, broken, reason):
    """A miscompiled graph (here: its output spoiled; once, a TorchInductor cache of another CPU capability gave NaN)
    is caught at its first batch, and the run goes on eager with the eager features."""
    monkeypatch.setattr(compiled.torch, "compile", lambda fn, **kwargs: lambda images: broken(fn(images)))
    encoder = small_encoder()
    exact, fast = (
        FrozenFeatureExtractor(encoder, autocast=False),
        FrozenFeatureExtractor(encoder, False, compile="live"),
    )
    pixels = frames(5)
    for count in (4, 5):
        torch.testing.assert_close(fast(pixels[:count]), exact(pixels[:count]), atol=FEATURE_ATOL, rtol=0)
    err = capsys.readouterr().err.strip().splitlines()
    assert (
        len(err) == 1
        and err[0].startswith("perf=fast: the encoder runs eager (the compiled graph")
        and reason in err[0]
    )


def test_rounding_is_not_a_mismatch():
    reference = torch.linspace(-10, 10, 192).reshape(4, 48)  # features of a few units, the largest 10
    assert compiled.graph_mismatch(reference.bfloat16().float(), reference) is None  # bf16: 0.03 at most
    assert compiled.graph_mismatch(reference + 0.6, reference) is not None  # beyond 5 % of the largest


def test_an_unknown_compile_mode_names_the_value():
    with pytest.raises(ValueError, match="compile='fastest'"):
        FrozenFeatureExtractor(small_encoder(), compile="fastest")


class TinyLoss(torch.nn.Module):
    """A stand-in loss module with ClipPPOLoss's outputs: a linear policy on ``obs`` fitted to ``target``."""

    def __init__(self) -> None:
        super().__init__()
        torch.manual_seed(0)
        self.net = torch.nn.Linear(6, 1)

    def forward(self, td: TensorDict) -> TensorDict:
        error = self.net(td["obs"]) - td["target"]
        loss = (error**2).mean()
        stats = {name: loss * (index + 1) for index, name in enumerate(PPO_STATS)}
        return TensorDict({"loss_critic": loss, "loss_entropy": 0 * loss, **stats}, batch_size=[])


def test_the_lean_ppo_update_takes_the_exact_update_s_steps():
    """Same minibatches in the same order, same steps: parameters and diagnostics equal within rounding."""
    from ttt_mc.assembly.builders import build_buffer

    generator = torch.Generator().manual_seed(1)
    batch = TensorDict(
        {
            "obs": torch.randn(64, 6, generator=generator),
            "target": torch.randn(64, 1, generator=generator),
            "pixels": torch.zeros(64, 3, 4, 4, dtype=torch.uint8),
        },
        batch_size=[64],
    )
    results = {}
    for lean in (False, True):
        loss = TinyLoss()
        optimizer = torch.optim.Adam(loss.parameters(), lr=1e-2)
        buffer = build_buffer(64, 4, torch.device("cpu"))
        buffer.extend(batch)
        minibatches = sequential_minibatches(batch, 4) if lean else lambda b=buffer: b
        stats = ppo_update(
            minibatches, loss, optimizer, epochs=3, lr_at=lambda e: 1e-2, max_grad_norm=0.5, iteration=1, lean=lean
        )
        results[lean] = (stats, [p.detach().clone() for p in loss.parameters()])
    (exact_stats, exact_params), (lean_stats, lean_params) = results[False], results[True]
    for exact_param, lean_param in zip(exact_params, lean_params, strict=True):
        torch.testing.assert_close(lean_param, exact_param, atol=1e-6, rtol=1e-6)
    assert lean_stats.keys() == exact_stats.keys()
    for name in exact_stats:
        assert lean_stats[name] == pytest.approx(exact_stats[name], rel=1e-5), name


def test_sequential_minibatches_are_the_buffer_s_and_leave_out_pixels():
    from ttt_mc.assembly.builders import build_buffer

    batch = TensorDict(
        {"index": torch.arange(12), "pixels": torch.zeros(12, 3, 2, 2, dtype=torch.uint8)}, batch_size=[12]
    )
    buffer = build_buffer(12, 3, torch.device("cpu"))
    buffer.extend(batch)
    lean = sequential_minibatches(batch, 3)()
    assert [mb["index"].tolist() for mb in lean] == [mb["index"].tolist() for mb in buffer]
    assert all("pixels" not in mb for mb in lean)
