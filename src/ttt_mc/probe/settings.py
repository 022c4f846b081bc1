"""The probe's settings (``conf/probe.yaml``), read once: which frames, which encoders, which scenes."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from ttt_mc.assembly.config import AugmentationConfig
from ttt_mc.augment import AUGMENTS
from ttt_mc.envs.factory import task_with_options
from ttt_mc.envs.task_config import TaskConfig
from ttt_mc.errors import UserError
from ttt_mc.models.encoder_config import EncoderConfig
from ttt_mc.probe.frames import view_target
from ttt_mc.ttt.settings import TTTSettings
from ttt_mc.typed_config import count, setting, unit_interval

MIN_FRAMES = 8  # fewer selected frames than this in a split: no score


@dataclass(kw_only=True)
class ProbeTTTSettings(TTTSettings):
    """``ttt``: the training loop's TTT round (``conf/ttt/paper.yaml``'s settings), called ``rounds`` times on the
    fitting frames (``every_k`` is training's; ``steps: epoch`` is one pass over the fitting frames)."""

    rounds: int = count(minimum=0)


@dataclass(kw_only=True)
class ProbeConfig:
    """``conf/probe.yaml``: which frames, which encoders, which read-outs."""

    task: TaskConfig
    encoder: EncoderConfig
    target: str | None  # which of the task's view targets (TaskSpec.view_targets); None: its object
    image_size: int = count()
    num_envs: int = count()
    episode_length: int = count()
    every: int = count()
    scripted_prob: float = unit_interval(low_open=False)
    frames: int = count(minimum=4 * MIN_FRAMES)  # the last quarter of them choose the penalty
    test_frames: int = count(minimum=MIN_FRAMES)
    seed: int = count(minimum=0)
    autocast: bool
    threads: int | None = count()
    pixel_grid: int = count()
    ttt: ProbeTTTSettings
    run: str | None
    transfer: dict[str, Any] = setting("a mapping of scene options")
    augments: list[str] = setting(
        f"a list of augmentations, each one of {', '.join(AUGMENTS[1:])}",
        lambda names: all(name in AUGMENTS[1:] for name in names),
    )
    augmentation: AugmentationConfig  # their settings (conf/augmentation/default.yaml, training's)
    json: str | None  # a file for the tables as JSON (what python -m ttt_mc.probe.figure reads); None: print only


def scene_options(cfg: ProbeConfig, shifted: bool = False) -> dict:
    """The task's scene overrides (``+task.env.lighting=dim``, ...) for every frame the probe collects, with
    ``transfer``'s on top where ``shifted``; the probe's own ``episode_length`` sets the episodes, so no scene may."""
    sources = {"task.env": cfg.task.env, **({"transfer": cfg.transfer} if shifted and cfg.transfer else {})}
    options = {}
    for name, scene in sources.items():
        scene = dict(scene)
        if (length := scene.pop("episode_length", None)) is not None:
            raise UserError(
                f"{name}.episode_length={length!r}: the probe's episodes are set by episode_length "
                "(conf/probe.yaml); expected scene options only (+task.env.lighting=dim, ...)"
            )
        options.update(scene)
    try:
        task_with_options(cfg.task.name, options)
    except ValueError as error:  # an option the task lacks, a value the option lacks
        raise UserError(f"{' + '.join(sources)}: {error}") from None
    return options


def probe_target(cfg: ProbeConfig) -> str:
    """The name of the thing probed for: ``target``, checked against the task's view targets, or the task's
    object (its first) where ``target`` is unset."""
    task, _ = task_with_options(cfg.task.name, scene_options(cfg))
    try:
        return view_target(task, cfg.target)[0]
    except ValueError as error:
        raise UserError(str(error)) from None
