"""Evaluate a trained run (or the scripted controller) on its task or a shifted one; write CSV, JSON and GIF.

:func:`evaluate` takes the typed :class:`~ttt_mc.evaluation.settings.EvaluateSettings` (``python -m
ttt_mc.evaluate`` and the shift suite build them) and returns the summary. The policy is rebuilt with the
training builders from the run's typed config (:meth:`~ttt_mc.assembly.run_dir.RunDir.train_config`), its weights
from :meth:`~ttt_mc.assembly.run_dir.RunDir.model_state`.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import torch
from torchrl.envs import EnvBase

from ttt_mc._cli import compose_config
from ttt_mc._io import atomic_write_bytes
from ttt_mc.align import DeploymentAlignment, FeatureMoments
from ttt_mc.assembly.builders import PolicyModules
from ttt_mc.assembly.config import TrainConfig
from ttt_mc.assembly.from_config import env_from_config, policy_from_config, trained_mae
from ttt_mc.assembly.run_dir import BUILTIN_RUNS, CONFIG_FILE, MOMENTS_FILE, RunDir, read_feature_moments, run_path
from ttt_mc.devices import resolve_device
from ttt_mc.envs.factory import ENV_OPTIONS, scene_options, task_with_options
from ttt_mc.evaluation.recording import EpisodeRecorder
from ttt_mc.evaluation.settings import ALIGN, ROUND_MODES, EvaluateSettings, EvaluationError, TaskSelection
from ttt_mc.models import MaskedAutoencoderViT
from ttt_mc.rollout.episodes import ScriptedPolicy, run_episodes
from ttt_mc.ttt import DeploymentTTT
from ttt_mc.typed_config import typed_config


def evaluation_config(config: TrainConfig, settings: EvaluateSettings) -> TrainConfig:
    """The run's config with the evaluation's env count, render workers, seed and scene overrides (on top of the
    run's own ``task.env``), the scene checked by the envs' one reader of a task's options."""
    task = dataclasses.replace(config.task, env={**config.task.env, **settings.scene})
    task_with_options(task.name, scene_options(task), task.reward_scales)
    scale = dataclasses.replace(config.scale, num_envs=settings.num_envs, num_workers=settings.num_workers)
    return dataclasses.replace(config, task=task, scale=scale, seed=settings.seed)


MOMENTS_SEED_OFFSET = 500_009  # the plain-scene episodes that give an old run's feature moments: other initial states


def trained_policy(cfg: TrainConfig, env: EnvBase, state: dict, device: torch.device):
    """The run's rollout policy with its trained weights, and its modules (``mae``: None for the oracle)."""
    mae = trained_mae(cfg, state, device)
    if mae is not None:
        mae.eval()
    policy = policy_from_config(cfg, env, mae, device)
    policy.actor.load_state_dict(state["actor"])
    policy.critic.load_state_dict(state["critic"])
    if device.type == "cpu":
        return policy.rollout_policy, policy
    return lambda td: policy.rollout_policy(td.to(device)).to(env.device), policy


def deployment_adapter(
    settings: EvaluateSettings, mae: MaskedAutoencoderViT | None, autocast: bool
) -> DeploymentTTT | None:
    """The deployment-time TTT of ``adapt`` (its TTT settings, variants included), or None for ``adapt=off``."""
    adapt = settings.adapt
    if adapt.mode == "off":
        return None
    if mae is None:
        raise ValueError(f"adapt={adapt.mode} needs a pixel policy with an encoder; this run's method has none")
    return DeploymentTTT(
        mae,
        adapt.mode,
        settings.num_envs,
        every=adapt.every,
        window=adapt.window,
        settings=adapt,
        autocast=autocast,
        seed=settings.seed,
    )


def plain_scene_moments(cfg: TrainConfig, policy, modules: PolicyModules, episodes: int) -> FeatureMoments:
    """The cls feature's moments over the last ``cfg.feature_moments_frames`` frames of ``episodes`` episodes of
    ``policy`` on ``cfg``'s scene (the features the extractor gives the policy, recorded by a forward hook)."""
    seen: list[torch.Tensor] = []
    hook = modules.feature_extractor.module.register_forward_hook(lambda module, inputs, out: seen.append(out.cpu()))
    env = env_from_config(cfg, num_envs=cfg.scale.num_envs, seed=cfg.seed + MOMENTS_SEED_OFFSET)
    try:
        run_episodes(env, policy, episodes, deterministic=True)
    finally:
        hook.remove()
        env.close()
    return FeatureMoments.of(torch.cat(seen)[-cfg.feature_moments_frames :])


def training_moments(
    settings: EvaluateSettings, folder: Path, out: Path, checkpoint: Path, policy, modules: PolicyModules
) -> tuple[FeatureMoments, str]:
    """The training features' moments that ``adapt=align`` aligns to, and the file they are in: the run folder's
    (training writes them), else the ones computed for this checkpoint into ``out`` before, else computed now
    from plain-scene episodes of the run's own policy, saved into ``out`` (never into the run folder), with a line
    that says so."""
    if modules.feature_extractor is None:
        raise ValueError("adapt=align needs a pixel policy with a ViT encoder; this run's method has none")
    run = RunDir(folder)
    for path in (run.feature_moments, out / MOMENTS_FILE):
        state = read_feature_moments(path)
        if state is not None and state.get("checkpoint", str(checkpoint)) == str(checkpoint):
            return FeatureMoments.from_state_dict(state, str(path)), str(path)
    plain = evaluation_config(run.train_config(), dataclasses.replace(settings, task=TaskSelection(name=None, env={})))
    episodes = settings.adapt.moments_episodes
    moments = plain_scene_moments(plain, policy, modules, episodes)
    path = run.save_feature_moments({**moments.state_dict(), "checkpoint": str(checkpoint), "episodes": episodes}, out)
    print(
        f"{folder} has no {MOMENTS_FILE} (trained before training wrote one): the cls feature's moments computed "
        f"from {episodes} plain-scene episodes of its policy ({moments.frames} frames), saved to {path}"
    )
    return moments, str(path)


def alignment_adapter(
    settings: EvaluateSettings, modules: PolicyModules, moments: FeatureMoments, autocast: bool
) -> DeploymentAlignment:
    """``adapt=align``'s feature alignment (variant ``adapt.align``) of the policy's cls feature to ``moments``."""
    adapt = settings.adapt
    return DeploymentAlignment(
        modules.feature_extractor.module,
        moments,
        adapt.align,
        settings.num_envs,
        every=adapt.every,
        window=adapt.window,
        settings=adapt,
        autocast=autocast,
        seed=settings.seed,
        reset=adapt.align_reset,
    )


def shift_label(shift: Mapping[str, object] | None) -> str:
    """The scene overrides an evaluation ran under, as one label: ``lighting=dim``; ``none`` for the run's scene.

    Env options that are not scene changes (``episode_length``) are left out."""
    scene = sorted((key, value) for key, value in (shift or {}).items() if key not in ENV_OPTIONS)
    return ",".join(f"{key}={value}" for key, value in scene) or "none"


def run_folder(settings: EvaluateSettings) -> Path | None:
    """The run folder named by ``run=`` (a path or ``builtin:NAME``) or holding ``checkpoint=``."""
    if settings.run is not None:
        folder = run_path(settings.run)
    elif settings.checkpoint is not None:
        folder = Path(settings.checkpoint).parent
    elif settings.policy == "trained":
        raise EvaluationError("give run=RUN_FOLDER or checkpoint=PATH (or policy=scripted task=NAME)")
    else:
        return None
    if not RunDir(folder).config.is_file():
        raise EvaluationError(f"{folder} is not a ttt_mc run folder (no {CONFIG_FILE})")
    return folder


def checkpoint_path(settings: EvaluateSettings, folder: Path | None) -> Path | None:
    """The checkpoint a trained policy loads (``checkpoint=``, else the run's); None for the scripted one."""
    if settings.policy == "scripted":
        return None
    checkpoint = Path(settings.checkpoint) if settings.checkpoint is not None else RunDir(folder).checkpoint
    if not checkpoint.is_file():
        raise EvaluationError(f"no checkpoint at {checkpoint}")
    return checkpoint


def run_config(settings: EvaluateSettings, folder: Path | None) -> TrainConfig:
    """The run's typed config, or (scripted controller without a run) the default config on ``task=``."""
    if folder is not None:
        return RunDir(folder).train_config()
    if settings.task.name is None:
        raise EvaluationError("policy=scripted without a run needs task=NAME")
    return typed_config(TrainConfig, compose_config("config", [f"task={settings.task.name}"]))


def output_dir(settings: EvaluateSettings, folder: Path | None) -> Path:
    """``out``, else the run's ``eval/``: ``runs/scripted/eval`` for the scripted controller without a run,
    ``runs/builtin/NAME/eval`` for a run shipped with the package (whose folder may not be writable)."""
    if settings.out is not None:
        return Path(settings.out)
    if folder is None:
        return RunDir(Path("runs") / "scripted").eval_dir
    if folder.parent == BUILTIN_RUNS:
        return RunDir(Path("runs") / "builtin" / folder.name).eval_dir
    return RunDir(folder).eval_dir


def summary_path(settings: EvaluateSettings) -> Path:
    """Where :func:`evaluate` writes the summary of ``settings`` (the shift suite skips what is there)."""
    return output_dir(settings, run_folder(settings)) / f"{settings.output_name()}.json"


def evaluate(settings: EvaluateSettings) -> dict:
    """Evaluate what ``settings`` names (a run, a checkpoint or the scripted controller) on its scene with the
    scene overrides; write ``eval/<name>.csv``, ``.json`` and ``.gif`` (into the run folder, or ``out``) and
    return the summary (its ``files``: what was written; its ``shift``: the scene overrides, so that results
    can be grouped by condition)."""
    folder = run_folder(settings)
    checkpoint = checkpoint_path(settings, folder)
    cfg = evaluation_config(run_config(settings, folder), settings)
    out, name, shift = output_dir(settings, folder), settings.output_name(), settings.scene
    torch.set_num_threads(settings.threads)
    device = resolve_device(settings.device)
    state = RunDir(checkpoint.parent).model_state(checkpoint) if settings.policy == "trained" else None
    env = env_from_config(cfg, num_envs=cfg.scale.num_envs, seed=cfg.seed)
    moments_file = None
    try:
        if state is None:
            policy, adapter = ScriptedPolicy(env), None
        else:
            policy, modules = trained_policy(cfg, env, state, device)
            if settings.adapt.mode == ALIGN:
                moments, moments_file = training_moments(settings, folder, out, checkpoint, policy, modules)
                adapter = alignment_adapter(settings, modules, moments, cfg.autocast)
            else:
                adapter = deployment_adapter(settings, modules.mae, cfg.autocast)
        recorder = EpisodeRecorder(env, settings.gif.size, settings.gif.stride) if settings.gif.enabled else None
        results = run_episodes(
            env,
            policy,
            settings.episodes,
            deterministic=settings.deterministic,
            adapter=adapter,
            synchronous=settings.adapt.mode in ROUND_MODES,
            on_step=recorder,
        )
    finally:
        env.close()
    out.mkdir(parents=True, exist_ok=True)
    files = [results.write_csv(out / f"{name}.csv")]
    if recorder is not None:
        files.append(recorder.save(out / f"{name}.gif"))
    summary = {
        "name": name,
        "task": cfg.task.name,
        "method": cfg.method.name if settings.policy == "trained" else "scripted",
        "task_config": dataclasses.asdict(cfg.task),
        "shift": shift_label(shift),
        "checkpoint": None if checkpoint is None else str(checkpoint),
        "deterministic": bool(settings.deterministic),
        "seed": settings.seed,
        "num_envs": settings.num_envs,
        "adapt": dataclasses.asdict(settings.adapt),
        "adapt_updates": 0 if adapter is None else len(adapter.losses),
        "adapt_loss_mean": None if adapter is None or not adapter.losses else float(np.mean(adapter.losses)),
        "feature_moments": moments_file,
        **results.summary(),
    }
    json_path = out / f"{name}.json"
    files.append(json_path)
    summary["files"] = [str(path) for path in files]
    atomic_write_bytes(json_path, (json.dumps(summary, indent=2) + "\n").encode())
    return summary
