"""What test-time training does, as one object from the config to the hook, evaluation and deployment."""

from __future__ import annotations

from dataclasses import dataclass

from ttt_mc.typed_config import check_rules, count, learning_rate, one_of, unit_interval

OPTIMIZERS = ("sgd", "adam", "adamw")


@dataclass(frozen=True)
class TTTSettings:
    """The TTT settings of ``conf/method/ttt.yaml`` (``steps`` a count: the config resolves ``epoch``).

    ``every_k`` paces training's hook (policy iterations between rounds); deployment paces itself in env steps.
    The decoder warm-up trains a decoder for an encoder-only checkpoint before the first round. Bad values raise
    a :class:`~ttt_mc.errors.ConfigError` (a ``ValueError``) naming the field.
    """

    every_k: int = count(default=20)
    steps: int = count(default=16)  # gradient steps per round
    batch_size: int = count(default=64)
    mask_ratio: float = unit_interval(high_open=True, default=0.75)
    optimizer: str = one_of(OPTIMIZERS, default="sgd")  # sgd: momentum 0.9, as TTT-MAE
    lr: float = learning_rate(default=1e-3)
    decoder_warmup_steps: int = count(minimum=0, default=200)
    decoder_warmup_frames: int = count(default=1024)

    def __post_init__(self) -> None:
        check_rules(type(self), self)
