"""The schema of a ``conf/encoder`` group, shared by every command that composes one (training, pre-training,
the probe)."""

from __future__ import annotations

from dataclasses import dataclass

from ttt_mc.models.checkpoints import BUILTIN
from ttt_mc.models.mae import SIZES
from ttt_mc.typed_config import one_of, setting


@dataclass(kw_only=True)
class EncoderConfig:
    """``conf/encoder``: the ViT size and the checkpoint it starts from (the resolution is ``scale.image_size``)."""

    name: str = one_of(list(SIZES))
    checkpoint: str | None = setting(f"a checkpoint file, {BUILTIN!r} or null")
