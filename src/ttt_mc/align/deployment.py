"""``adapt=align``: the policy's cls feature aligned to the training frames' moments while it acts.

Two variants (``adapt.align``):

- ``recolor`` (``recolor_diagonal``: the variances alone): no gradient. Each step's features of the running
  episodes update running test moments (:class:`~ttt_mc.align.recolor.Recolor`), and a forward hook on the
  policy's feature extractor re-colours what it hands the projector. The extractor runs twice a step for it (once
  for the statistics of the running episodes' rows, once for the policy).
- ``gradient``: TTT++'s loss on the encoder's block LayerNorms (:class:`~ttt_mc.align.gradient.NormAlignment`),
  every ``every`` env steps, ``steps`` steps on random batches of the last ``window`` frames, with a queue of
  earlier features.

Both reset at every episode round by default (``reset="round"``), as ``adapt=episodic`` does: the trained weights, a
fresh optimizer and empty statistics; all envs of the batch start together (``run_episodes(..., synchronous=True)``).
With ``reset="never"`` what they learnt of the deployment scene carries over from round to round, as ``adapt=online``
and TTT++'s test stream do.
"""

from __future__ import annotations

import copy
from collections import deque

import numpy as np
import torch
from tensordict import TensorDictBase

from ttt_mc.align.gradient import NormAlignment, moment_distance
from ttt_mc.align.moments import FeatureMoments
from ttt_mc.align.recolor import Recolor
from ttt_mc.models.policy import FrozenFeatureExtractor
from ttt_mc.ttt.deployment import check_pacing
from ttt_mc.ttt.settings import ALIGN_VARIANTS, GRADIENT, RECOLOR_DIAGONAL, RECOLOR_VARIANTS, TTTSettings

ROUND, NEVER = "round", "never"
ALIGN_RESETS = (ROUND, NEVER)  # when the alignment forgets the deployment scene: at every round of episodes, or never


class DeploymentAlignment:
    """Aligns what ``extractor`` (the policy's) gives the projector to ``target``, the training features' moments.

    ``losses``: per step (recolor) the TTT++ distance of the running test moments to the target before the
    re-colouring, per adaptation (gradient) the mean alignment loss of its steps."""

    def __init__(
        self,
        extractor: FrozenFeatureExtractor,
        target: FeatureMoments,
        variant: str,
        num_envs: int,
        *,
        every: int,
        window: int,
        settings: TTTSettings,
        autocast: bool = True,
        seed: int = 0,
        pixel_key: str = "pixels",
        reset: str = ROUND,
    ) -> None:
        if variant not in ALIGN_VARIANTS:
            raise ValueError(f"unknown feature alignment {variant!r}; expected one of {ALIGN_VARIANTS}")
        if reset not in ALIGN_RESETS:
            raise ValueError(f"reset={reset!r}: expected one of {', '.join(ALIGN_RESETS)}")
        check_pacing(every, window, num_envs)
        if extractor.feature != "cls":
            raise ValueError(f"adapt=align aligns the cls feature; this policy reads {extractor.feature!r}")
        width = extractor.encoder.cls_token.shape[-1]
        if target.dim != width:
            raise ValueError(f"the feature moments are {target.dim}-dimensional, the encoder's cls feature {width}")
        self.extractor, self.target, self.variant, self.num_envs = extractor, target, variant, num_envs
        self.every, self.pixel_key, self.settings, self.reset = every, pixel_key, settings, reset
        self.losses: list[float] = []
        self.frames: deque[torch.Tensor] = deque(maxlen=window)
        self.steps_seen = 0
        self.generator = torch.Generator().manual_seed(int(seed))
        self.recolor = None
        if variant in RECOLOR_VARIANTS:
            self.recolor = Recolor(target, settings.align_prior, diagonal=variant == RECOLOR_DIAGONAL)
        self.alignment = None
        if variant == GRADIENT:
            self.alignment = NormAlignment(extractor.encoder, target, settings, settings.align_queue, autocast)
            self.trained_encoder = copy.deepcopy(extractor.encoder.state_dict())
        self._observing = False
        self._hook = extractor.register_forward_hook(self._recolored) if self.recolor is not None else None

    def _recolored(self, module: torch.nn.Module, inputs: tuple, features: torch.Tensor) -> torch.Tensor:
        return features if self._observing else self.recolor(features)

    def episode_start(self, env_ids: np.ndarray) -> None:
        """A new round: back to the trained encoder and no statistics (all envs start together); with
        ``reset="never"``, nothing."""
        if self.reset == NEVER:
            return
        if len(env_ids) != self.num_envs:
            raise RuntimeError(
                f"feature alignment resets what all {self.num_envs} envs share, but only envs {env_ids.tolist()} "
                "start an episode; run the episodes in synchronous rounds"
            )
        self.restore()

    def restore(self) -> None:
        """The trained encoder weights, a fresh optimizer, no frames or statistics."""
        if self.alignment is not None:
            self.extractor.encoder.load_state_dict(self.trained_encoder)
            self.alignment.reset()
        if self.recolor is not None:
            self.recolor.reset()
        self.frames.clear()
        self.steps_seen = 0

    def observe(self, td: TensorDictBase) -> None:
        """recolor: the running rows' features join the test moments; gradient: their frames join the window,
        and every ``every``-th step the LayerNorms take their steps."""
        pixels = td[self.pixel_key]
        self.steps_seen += 1
        if self.recolor is not None:
            self._observing = True
            try:
                self.recolor.observe(self.extractor(pixels))
            finally:
                self._observing = False
            mean, cov = self.recolor.test_moments() or (self.target.mean, self.target.cov)
            self.losses.append(float(moment_distance(mean, cov, self.target)))
            return
        self.frames.extend(pixels.unbind(0))
        if self.steps_seen % self.every == 0:
            self.losses.append(self._adapt())

    def _adapt(self) -> float:
        frames, batch = list(self.frames), self.settings.batch_size
        losses = []
        for _ in range(self.settings.steps_for(len(frames))):
            index = torch.randint(len(frames), (min(batch, len(frames)),), generator=self.generator)
            losses.append(self.alignment.step(torch.stack([frames[i] for i in index])))
        return sum(losses) / len(losses)

    def close(self) -> None:
        """Take the re-colouring hook off the extractor (the policy acts on its own features again)."""
        if self._hook is not None:
            self._hook.remove()
            self._hook = None
