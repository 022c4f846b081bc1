"""``python -m ttt_mc.evaluate run=RUN_FOLDER [key=value ...]``: evaluate a trained policy, optionally adapting.

Arguments are ``key=value`` pairs: evaluation settings of ``conf/evaluate.yaml`` (``episodes=50``,
``adapt=episodic``, ``adapt.every=5``, ``gif.enabled=false``, ...) and scene overrides of the run's task
(``task.env.distractor=size``, ``task.env.lighting=dim``). Writes
``eval/<name>.csv`` (one row per episode), ``eval/<name>.json`` (the summary) and ``eval/<name>.gif`` into the run
folder and prints the success rate with its 95 % Wilson interval.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence
from pathlib import Path

from omegaconf import DictConfig, OmegaConf, open_dict

from ttt_mc._paths import config_dir
from ttt_mc.training.run_dir import CONFIG_FILE, RunDir

POLICIES = ("trained", "scripted")
USAGE = __doc__


class EvaluationError(ValueError):
    """A user error: printed as one line, exit status 2."""


def parse_arguments(argv: Sequence[str]) -> tuple[DictConfig, dict]:
    """``key=value`` arguments -> (evaluation settings, scene overrides of the task)."""
    settings = OmegaConf.load(config_dir() / "evaluate.yaml")
    dotted, scene = [], {}
    for argument in argv:
        key, sep, value = argument.partition("=")
        if not sep or not key:
            raise EvaluationError(f"expected key=value, got {argument!r}")
        if key.startswith("task."):
            option = key.removeprefix("task.env.")
            if option == key or not option or "." in option:  # only scene options can change at test time
                raise EvaluationError(f"{key!r} is not a scene option (expected task.env.NAME=VALUE)")
            scene[option] = OmegaConf.from_dotlist([f"v={value}"]).v
        elif key in ("adapt", "adapt.mode"):
            dotted.append(f"adapt.mode='{value}'")  # quoted: YAML would read off as false
        elif OmegaConf.select(settings, key, default="__missing__") == "__missing__":
            valid = sorted(k for k in settings if k != "adapt") + ["adapt", "task.env.*"]
            raise EvaluationError(f"unknown setting {key!r}; valid settings: {valid}")
        else:
            dotted.append(f"{key}={value}")
    settings = OmegaConf.merge(settings, OmegaConf.from_dotlist(dotted))
    check_settings(settings)
    return settings, scene


def check_settings(settings: DictConfig) -> None:
    from ttt_mc.ttt import ADAPT_MODES

    if settings.policy not in POLICIES:
        raise EvaluationError(f"policy={settings.policy!r}; expected one of {POLICIES}")
    if str(settings.adapt.mode) not in ADAPT_MODES:
        raise EvaluationError(f"adapt={settings.adapt.mode!r}; expected one of {ADAPT_MODES}")
    for key in ("episodes", "num_envs", "num_workers", "threads", "gif.size", "gif.stride"):
        value = OmegaConf.select(settings, key)
        if isinstance(value, bool) or not isinstance(value, int) or value <= 0:
            raise EvaluationError(f"{key} must be a positive integer, got {value!r}")
    for key in ("deterministic", "gif.enabled"):
        if not isinstance(OmegaConf.select(settings, key), bool):
            raise EvaluationError(f"{key} must be true or false, got {OmegaConf.select(settings, key)!r}")
    if isinstance(settings.seed, bool) or not isinstance(settings.seed, int):
        raise EvaluationError(f"seed must be an integer, got {settings.seed!r}")
    if settings.policy == "trained" and settings.run is None and settings.checkpoint is None:
        raise EvaluationError("give run=RUN_FOLDER or checkpoint=PATH (or policy=scripted task=NAME)")
    if settings.policy == "scripted" and str(settings.adapt.mode) != "off":
        raise EvaluationError("the scripted controller acts on the oracle state: there is no encoder to adapt")


def run_folder(settings: DictConfig) -> Path | None:
    """The run folder named by ``run=`` or holding ``checkpoint=``."""
    if settings.run is not None:
        folder = Path(settings.run)
    elif settings.checkpoint is not None:
        folder = Path(settings.checkpoint).parent
    else:
        return None
    if not RunDir(folder).config.is_file():
        raise EvaluationError(f"{folder} is not a ttt_mc run folder (no {CONFIG_FILE})")
    return folder


def run_config(settings: DictConfig, folder: Path | None) -> DictConfig:
    """The run's saved config, or (scripted controller without a run) the default config on ``task=``."""
    if folder is not None:
        run = RunDir(folder)
        cfg = run.load_config()
        missing = [key for key in ("task", "method", "scale", "encoder") if key not in cfg]
        if missing:
            raise EvaluationError(f"{run.config} is not a ttt_mc training config (no {missing})")
        return cfg
    if settings.task is None:
        raise EvaluationError("policy=scripted without a run needs task=NAME")
    from hydra import compose, initialize_config_dir

    with initialize_config_dir(str(config_dir()), version_base=None):
        return compose("config", overrides=[f"task={settings.task}"])


def set_scene_options(cfg: DictConfig, options: dict) -> None:
    """Scene overrides on top of the run's own ``task.env``."""
    with open_dict(cfg):
        for key, value in options.items():
            cfg.task.env[key] = value


def output_name(settings: DictConfig, scene: dict) -> str:
    if settings.name is not None:
        return str(settings.name)
    parts = [f"{key}-{value}" for key, value in sorted(scene.items())] or ["default"]
    parts.append("scripted" if settings.policy == "scripted" else f"adapt-{settings.adapt.mode}")
    return "_".join(parts)


def main(argv: Sequence[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if any(a in ("-h", "--help") for a in argv):
        print(USAGE)
        return 0
    os.environ.setdefault("MUJOCO_GL", "egl")  # before MuJoCo is first imported
    try:
        settings, scene = parse_arguments(argv)
        folder = run_folder(settings)
        checkpoint = checkpoint_path(settings, folder)
        if checkpoint is not None and not checkpoint.is_file():
            raise EvaluationError(f"no checkpoint at {checkpoint}")
        cfg = run_config(settings, folder)
        set_scene_options(cfg, scene)
        out = Path(settings.out) if settings.out is not None else RunDir(folder or Path("runs") / "scripted").eval_dir
        from ttt_mc.evaluation.evaluate import evaluate

        summary = evaluate(cfg, settings, out, output_name(settings, scene), checkpoint, shift=scene)
    except (EvaluationError, ValueError, FileNotFoundError) as error:
        print(f"ttt_mc.evaluate: {error}", file=sys.stderr)
        return 2
    low, high = summary["success_low"], summary["success_high"]
    print(
        f"{summary['name']}: success {100 * summary['success_rate']:.1f} % [{100 * low:.1f}, {100 * high:.1f}] "
        f"(95 % Wilson, n={summary['episodes']}), mean return {summary['mean_return']:.2f}, "
        f"mean length {summary['mean_length']:.1f}"
    )
    print(f"written: {', '.join(summary['files'])}")
    return 0


def checkpoint_path(settings: DictConfig, folder: Path | None) -> Path | None:
    if settings.policy == "scripted":
        return None
    return Path(settings.checkpoint) if settings.checkpoint is not None else RunDir(folder).checkpoint
