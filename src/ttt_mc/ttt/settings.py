"""What test-time training does, as one object from the config to the hook, evaluation and deployment."""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any

from ttt_mc.typed_config import check_rules, count, learning_rate, one_of, rule_of, setting, unit_interval

OPTIMIZERS = ("sgd", "adam", "adamw")
TRAINABLE = ("all", "norms", "last_blocks")
ANCHORS = ("none", "weights", "features")
MAX_ANCHOR_WEIGHT = 1e6  # an anchor_weight beyond this is a typo
# The TTT variants (ttt_mc.ttt.variants) at the paper's TTT: the defaults of TTTSettings and of method.ttt, so that
# a run saved before the variants existed resumes with the behaviour it had.
VARIANT_DEFAULTS: dict[str, object] = {
    "loss_on_visible": False,
    "trainable": "all",
    "last_blocks": 2,
    "anchor": "none",
    "anchor_weight": 1.0,
}


@dataclass(frozen=True)
class TTTSettings:
    """The TTT settings of ``conf/method/ttt.yaml`` (``steps`` a count: the config resolves ``epoch``).

    ``every_k`` paces training's hook (policy iterations between rounds); deployment paces itself in env steps.
    The decoder warm-up trains a decoder for an encoder-only checkpoint before the first round. The last five
    choose a TTT variant (:mod:`ttt_mc.ttt.variants`; ``last_blocks`` is checked against the encoder's depth when
    the variant is built). Bad values raise a :class:`~ttt_mc.errors.ConfigError` (a ``ValueError``) naming the
    field.
    """

    every_k: int = count(default=20)
    steps: int = count(default=16)  # gradient steps per round
    batch_size: int = count(default=64)
    mask_ratio: float = unit_interval(high_open=True, default=0.75)
    optimizer: str = one_of(OPTIMIZERS, default="sgd")  # sgd: momentum 0.9, as TTT-MAE
    lr: float = learning_rate(default=1e-3)
    decoder_warmup_steps: int = count(minimum=0, default=200)
    decoder_warmup_frames: int = count(default=1024)
    loss_on_visible: bool = setting(
        "true or false", lambda value: isinstance(value, bool), default=VARIANT_DEFAULTS["loss_on_visible"]
    )
    trainable: str = one_of(TRAINABLE, default=VARIANT_DEFAULTS["trainable"])
    last_blocks: int = count(default=VARIANT_DEFAULTS["last_blocks"])  # at most the encoder's depth
    anchor: str = one_of(ANCHORS, default=VARIANT_DEFAULTS["anchor"])
    anchor_weight: float = setting(
        f"a number in (0, {MAX_ANCHOR_WEIGHT:g}]",
        lambda value: 0 < value <= MAX_ANCHOR_WEIGHT,
        default=VARIANT_DEFAULTS["anchor_weight"],
    )

    def __post_init__(self) -> None:
        check_rules(type(self), self)


@dataclass(kw_only=True)
class TTTRoundConfig:
    """The fields a command's TTT config (``method.ttt``, the probe's ``ttt``) shares with :class:`TTTSettings`,
    with their rules: what a round trains on and with, then the TTT variant, whose defaults (the paper's TTT) fill
    in for runs saved before the variants existed."""

    batch_size: int = rule_of(TTTSettings, "batch_size")
    mask_ratio: float = rule_of(TTTSettings, "mask_ratio")
    optimizer: str = rule_of(TTTSettings, "optimizer")
    lr: float = rule_of(TTTSettings, "lr")
    loss_on_visible: bool = rule_of(TTTSettings, "loss_on_visible", default=VARIANT_DEFAULTS["loss_on_visible"])
    trainable: str = rule_of(TTTSettings, "trainable", default=VARIANT_DEFAULTS["trainable"])
    last_blocks: int = rule_of(TTTSettings, "last_blocks", default=VARIANT_DEFAULTS["last_blocks"])
    anchor: str = rule_of(TTTSettings, "anchor", default=VARIANT_DEFAULTS["anchor"])
    anchor_weight: float = rule_of(TTTSettings, "anchor_weight", default=VARIANT_DEFAULTS["anchor_weight"])

    def settings(self, **resolved: Any) -> TTTSettings:
        """The :class:`TTTSettings` of this config's fields of the same names, ``resolved`` replacing or adding
        some (``steps: epoch`` counted, ``every_k``); bad values raise a ConfigError naming the field."""
        shared = {spec.name for spec in fields(TTTSettings)} & {spec.name for spec in fields(self)}
        return TTTSettings(**({name: getattr(self, name) for name in shared} | resolved))
