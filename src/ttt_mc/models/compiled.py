"""The fast path's encoder forward: compiled by TorchInductor at one batch size, weights frozen in where they never
change.

Inductor fuses the encoder's norms, GELUs, softmaxes and residual adds into the matrix products' neighbours, and with
``freeze`` it folds the weights into the graph as constants, which lets oneDNN keep them prepacked for its kernels
(on a 2-core AVX2 EPYC, fp32, 32 images at 64 px: 1.37x the eager forward; frozen-weight graphs only where the
encoder never changes, since a graph with weights folded in would not see a TTT update). Features differ from the
eager path's in float rounding only (``tests/test_fast_path.py`` bounds it).

One graph serves every batch: inputs run in chunks of the first batch's size, the last chunk padded with zeros, so
the collector's steps, the next-step features of episode ends and evaluation never trigger a recompile (each one
costs tens of seconds on two cores). Where compiling cannot work (no C++ compiler for Inductor's CPU kernels, an
unsupported op), or where a new graph's first batch disagrees with the eager forward (a miscompile, or a
TorchInductor cache written under another CPU capability: it gave NaN features once), it says so in one line and
runs the eager forward instead; it never fails a run.
"""

from __future__ import annotations

import os
import shutil
import sys
from collections.abc import Callable

import torch

Forward = Callable[[torch.Tensor], torch.Tensor]
# a new graph's first batch may differ from the eager forward's by this fraction of the largest feature (bf16 rounding
# and fused kernels stay far below it: tests/test_fast_path.py); more, or a non-finite feature, is a broken graph
MISMATCH_FRACTION = 0.05


def inductor_compiler_missing() -> str | None:
    """Why Inductor cannot build CPU kernels here (no C++ compiler on PATH), or None when it can."""
    compiler = os.environ.get("CXX", "c++")
    if shutil.which(compiler) is None and shutil.which("g++") is None and shutil.which("clang++") is None:
        return f"no C++ compiler ({compiler}, g++ or clang++) on PATH for Inductor's CPU kernels"
    return None


def say_eager(reason: str) -> None:
    """The one line the fast path prints when its compiled encoder falls back to the eager one."""
    print(f"perf=fast: the encoder runs eager ({reason})", file=sys.stderr)


def graph_mismatch(features: torch.Tensor, reference: torch.Tensor) -> str | None:
    """Why a compiled graph's ``features`` are not the eager ``reference`` (beyond rounding), or None when they are."""
    if not torch.isfinite(features).all() and torch.isfinite(reference).all():
        return "the compiled graph gave non-finite features where the eager forward does not"
    difference = (features.float() - reference.float()).abs().max().item()
    scale = max(reference.float().abs().max().item(), 1.0)
    if difference > MISMATCH_FRACTION * scale:
        return (
            f"the compiled graph's features differ from the eager forward's by {difference:.3g} (largest {scale:.3g})"
        )
    return None


class CompiledForward:
    """``forward`` (images (N, ...) -> features (N, ...), no gradients) compiled at a few batch sizes.

    ``sizes``: the batch sizes that get a graph of their own (the collector's env count, the evaluation env's); None:
    the first call's. Any other batch runs in chunks of the largest, the last chunk zero-padded to the smallest size
    that holds it. ``freeze``: the weights ``forward`` reads are folded into the graph; make a new one when they
    change. Dynamo keys its cache by code, not by weights, so compiling a frozen graph first clears that cache (every
    other compiled function of the process compiles again at its next call).
    """

    def __init__(self, forward: Forward, *, freeze: bool, sizes: tuple[int, ...] | None = None) -> None:
        self.eager = forward
        self.freeze = freeze
        self.sizes = sorted(set(sizes)) if sizes else []
        self._compiled: Forward | None = None
        self._built: set[int] = set()  # the sizes compiled so far
        self.fallback = inductor_compiler_missing()  # why the eager forward runs instead; None while compiled
        if self.fallback is not None:
            say_eager(self.fallback)

    def _call(self, images: torch.Tensor) -> torch.Tensor:
        """One compiled batch (compiled at its first call; on failure, such as an unsupported op or a kernel that
        does not build, say so and go eager for good)."""
        if self._compiled is None:
            if self.freeze:  # dynamo's cache would reuse a graph of other (or older) weights whose guards still pass
                torch._dynamo.reset()
            self._compiled = torch.compile(self.eager, dynamic=False, fullgraph=True)
        try:
            with torch._inductor.config.patch(freezing=self.freeze):
                features = self._compiled(images)
        except Exception as error:
            if len(images) in self._built:  # a graph that ran before: not a compile failure
                raise
            self.fallback = f"torch.compile failed: {type(error).__name__}: {str(error).splitlines()[0][:200]}"
            say_eager(self.fallback)
            return self.eager(images)
        if len(images) not in self._built:
            reference = self.eager(images)
            if mismatch := graph_mismatch(features, reference):
                self.fallback = mismatch
                say_eager(self.fallback)
                return reference
        self._built.add(len(images))
        return features

    @torch.no_grad()
    def __call__(self, images: torch.Tensor) -> torch.Tensor:
        if self.fallback is not None:
            return self.eager(images)
        if not self.sizes:
            self.sizes = [len(images)]
        if len(images) in self.sizes:
            return self._call(images)
        outputs, largest = [], self.sizes[-1]
        for start in range(0, len(images), largest):
            part = images[start : start + largest]
            size = next(size for size in self.sizes if size >= len(part))
            padded = torch.cat([part, part.new_zeros(size - len(part), *part.shape[1:])]) if size > len(part) else part
            outputs.append(self._call(padded)[: len(part)])
            if self.fallback is not None:  # went eager on the way: the rest too
                return torch.cat([*outputs, self.eager(images[start + largest :])])
        return torch.cat(outputs)
