"""Policy building blocks of the pixel PPO controller (MVP's ``PixelActorCritic``), as plain ``nn.Module`` s.

They are wrapped into TensorDict modules by :mod:`ttt_mc.assembly.builders`; keeping them key-free lets other
pipelines use them with their own key names.
"""

from __future__ import annotations

import copy
import functools
import math
from collections.abc import Callable, Sequence

import torch
from torch import nn

from ttt_mc.models.compiled import CompiledForward
from ttt_mc.models.mae import ViTEncoder, normalize_pixels
from ttt_mc.models.precision import bf16_supported, with_bf16_matmul_weights

# What the policy reads of the encoder's tokens: MVP's cls token, or every patch token side by side (a departure
# from MVP: a linear probe reads the goal's image position better from them; docs/probe.md).
IMAGE_FEATURES = ("cls", "patch_grid")
COMPILE_MODES = (None, "frozen", "live")  # FrozenFeatureExtractor(compile=...): exact eager, or the fast path


class FrozenFeatureExtractor(nn.Module):
    """uint8 pixels -> the encoder's CLS token (``feature="cls"``, (N, D)) or its patch tokens (``"patch_grid"``,
    (N, L, D)) *before* its final norm, without gradients.

    This runs once per environment step during collection; the feature is stored in the batch so that PPO epochs
    never re-run the ViT (as MVP caches its backbone output). The encoder is held by reference, so a test-time
    training update of it is seen by the next rollout. Under bf16 autocast it runs a copy whose matmul weights are
    already bf16 (bit-identical features, 15-20 % faster at 64 px), re-made whenever the encoder's weights change.

    ``compile`` (the fast path, :mod:`ttt_mc.models.compiled`): ``"frozen"`` compiles the forward with the weights
    folded in, re-compiled whenever they change (for an encoder that never adapts); ``"live"`` compiles it once,
    reading the weights as they are (TTT changes them every K iterations). Either computes the cls feature with the
    last block run for the cls query alone (:meth:`ViTEncoder.forward_cls`), with a graph for each batch size of
    ``compile_sizes`` (:class:`~ttt_mc.models.compiled.CompiledForward`). None: the exact eager path.
    """

    def __init__(
        self,
        encoder: ViTEncoder,
        autocast: bool = True,
        feature: str = "cls",
        compile: str | None = None,
        compile_sizes: tuple[int, ...] = (),
    ) -> None:
        super().__init__()
        if feature not in IMAGE_FEATURES:
            raise ValueError(f"feature={feature!r}: expected one of {IMAGE_FEATURES}")
        if compile not in COMPILE_MODES:
            raise ValueError(f"compile={compile!r}: expected one of {COMPILE_MODES}")
        self.encoder = encoder
        self.autocast = autocast
        self.feature = feature
        self.compile = compile
        self.compile_sizes = tuple(compile_sizes)
        # the encoder that runs (a bf16-weight copy under autocast) and its compiled forward, made for the weights
        # of _made_for; plain attributes keep them out of state_dict
        self._made: list = []
        self._made_for: tuple = ()

    def _weights_key(self) -> tuple:
        """Changes whenever the encoder's weights do: an optimizer step or a load bumps a tensor's version."""
        return tuple((p.data_ptr(), p._version) for p in self.encoder.parameters())

    def _inference_encoder(self, device: torch.device) -> nn.Module:
        """The encoder to run: under bf16 autocast its bf16-weight copy, refreshed after the encoder changed."""
        return self._runner(device)[0]

    def _runner(self, device: torch.device) -> tuple[nn.Module, Callable[[torch.Tensor], torch.Tensor]]:
        """(encoder to run, the pixels -> features function over it), made again after the weights changed where
        they are baked into either (the bf16 copy, the frozen graph)."""
        bf16 = self.autocast and bf16_supported(device)
        key = self._weights_key() if bf16 or self.compile == "frozen" else ()
        if not self._made or key != self._made_for:
            encoder = with_bf16_matmul_weights(self.encoder) if bf16 and self.compile != "live" else self.encoder
            forward = functools.partial(self._features, encoder, bf16)
            if self.compile is not None:
                forward = CompiledForward(forward, freeze=self.compile == "frozen", sizes=self.compile_sizes)
            self._made, self._made_for = [encoder, forward], key
        return self._made[0], self._made[1]

    def _features(self, encoder: nn.Module, bf16: bool, pixels: torch.Tensor) -> torch.Tensor:
        images = normalize_pixels(pixels)
        with torch.autocast(images.device.type, dtype=torch.bfloat16, enabled=bf16):
            if self.compile is not None and self.feature == "cls":
                return encoder.forward_cls(images).float()
            tokens = encoder.forward_tokens(images)
        return (tokens[:, 0] if self.feature == "cls" else tokens[:, 1:]).float()

    @torch.no_grad()
    def forward(self, pixels: torch.Tensor) -> torch.Tensor:
        return self._runner(pixels.device)[1](pixels)


class ImageProjector(nn.Module):
    """Cached feature -> final LayerNorm -> Linear(num_tokens x width, embed_dim), trained by PPO.

    The feature is the CLS token (..., D) when ``num_tokens`` is 1, else ``num_tokens`` patch tokens (..., L, D),
    each normed, then side by side. The LayerNorm starts as a copy of the encoder's final norm (MVP keeps that
    norm trainable); being a copy, PPO never changes the encoder itself, so MVP's encoder stays exactly frozen and
    only TTT moves it.
    """

    def __init__(self, encoder_norm: nn.LayerNorm, embed_dim: int, num_tokens: int = 1) -> None:
        super().__init__()
        self.norm = copy.deepcopy(encoder_norm)
        for parameter in self.norm.parameters():
            parameter.requires_grad_(True)
        self.num_tokens = num_tokens
        self.proj = nn.Linear(num_tokens * self.norm.normalized_shape[0], embed_dim)

    def forward(self, image_feature: torch.Tensor) -> torch.Tensor:
        normed = self.norm(image_feature)
        return self.proj(normed if self.num_tokens == 1 else normed.flatten(-2))


class JointEmbedder(nn.Module):
    """Proprioception (scaled joint positions and velocities) -> a linear joint embedding (MVP: no activation)."""

    def __init__(self, proprio_dim: int, embed_dim: int) -> None:
        super().__init__()
        self.linear = nn.Linear(proprio_dim, embed_dim)

    def forward(self, proprio: torch.Tensor) -> torch.Tensor:
        return self.linear(proprio)


def mlp(in_dim: int, hidden_sizes: Sequence[int], out_dim: int, output_gain: float) -> nn.Sequential:
    """SELU MLP with MVP's orthogonal init: gain sqrt(2) on hidden layers, ``output_gain`` on the last one."""
    layers: list[nn.Module] = []
    sizes = [in_dim, *hidden_sizes]
    for fan_in, fan_out in zip(sizes[:-1], sizes[1:], strict=True):
        layers += [nn.Linear(fan_in, fan_out), nn.SELU()]
    layers.append(nn.Linear(sizes[-1], out_dim))
    linears = [layer for layer in layers if isinstance(layer, nn.Linear)]
    for layer in linears[:-1]:
        nn.init.orthogonal_(layer.weight, gain=math.sqrt(2.0))
    nn.init.orthogonal_(linears[-1].weight, gain=output_gain)
    return nn.Sequential(*layers)


class GaussianActorHead(nn.Module):
    """Embedding -> (loc, scale) of a diagonal Gaussian with a state-independent learned log-std.

    MVP passes the *variance* as ``scale_tril`` of a MultivariateNormal, so its effective standard deviation is
    ``exp(log_std) ** 2``; we reproduce that quirk (``scale = exp(2 * log_std)``) because the published numbers
    were measured with it.
    """

    def __init__(self, in_dim: int, action_dim: int, hidden_sizes: Sequence[int], init_log_std: float = 0.0) -> None:
        super().__init__()
        self.mean = mlp(in_dim, hidden_sizes, action_dim, output_gain=0.01)
        self.log_std = nn.Parameter(torch.full((action_dim,), float(init_log_std)))

    def forward(self, embedding: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        loc = self.mean(embedding)
        scale = torch.exp(2.0 * self.log_std).expand_as(loc)
        return loc, scale


class ValueHead(nn.Module):
    """Embedding -> state value (separate network from the actor, as in MVP)."""

    def __init__(self, in_dim: int, hidden_sizes: Sequence[int]) -> None:
        super().__init__()
        self.net = mlp(in_dim, hidden_sizes, 1, output_gain=1.0)

    def forward(self, embedding: torch.Tensor) -> torch.Tensor:
        return self.net(embedding)
