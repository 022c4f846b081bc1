"""The analytic FLOP counts that benchmarks/throughput.py's arithmetic floor rests on match torch's own count."""

import importlib.util
from pathlib import Path

import pytest
import torch
from torch.nn.attention import SDPBackend, sdpa_kernel
from torch.utils.flop_counter import FlopCounterMode

from ttt_mc.models import build_encoder
from ttt_mc.models.mae import vit_size

FLOPS_FILE = Path(__file__).resolve().parents[1] / "benchmarks" / "flops.py"


@pytest.fixture(scope="module")
def flops():
    spec = importlib.util.spec_from_file_location("benchmark_flops", FLOPS_FILE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("img_size", [64, 112])
def test_encoder_flops_match_torchs_count_of_the_real_forward(flops, img_size):
    encoder = build_encoder("vit_tiny", img_size=img_size).eval()
    images = torch.zeros(2, 3, img_size, img_size)
    # the math attention kernel is plain matmuls, which the counter sees on every CPU
    with torch.no_grad(), sdpa_kernel(SDPBackend.MATH), FlopCounterMode(display=False) as counter:
        encoder(images)
    analytic = 2 * flops.encoder_flops_per_image(vit_size("vit_tiny"), img_size)
    assert counter.get_total_flops() == pytest.approx(analytic, rel=1e-3)


def test_vit_tiny_at_224_px_costs_the_1_3_g_multiply_adds_deit_reports(flops):
    # DeiT-Ti, the same ViT-Tiny, is listed at 1.3 G "FLOPs" that count multiply-adds (1.26 G)
    assert flops.encoder_flops_per_image(vit_size("vit_tiny"), 224) / 2 == pytest.approx(1.26e9, rel=0.02)


def test_encoder_matmuls_are_the_forwards_matrix_products_but_attentions(flops):
    size = vit_size("vit_tiny")
    encoder = build_encoder("vit_tiny", img_size=64)
    with torch.no_grad(), FlopCounterMode(display=False) as counter:
        flops.encoder_matmuls(encoder, images=3)()
    tokens = (64 // size.patch_size) ** 2 + 1
    attention = size.depth * 2 * 2 * tokens * tokens * size.embed_dim
    expected = 3 * (flops.encoder_flops_per_image(size, 64) - attention)
    assert counter.get_total_flops() == pytest.approx(expected, rel=1e-3)
