"""Evaluate a trained run (or the scripted controller) on its task or a shifted one; write CSV, JSON and GIF.

The policy is rebuilt with the training builders from the run's config; :func:`model_state` is the only code
that knows the checkpoint's layout.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import torch
from omegaconf import DictConfig, OmegaConf, open_dict
from torchrl.envs import EnvBase

from ttt_mc._io import atomic_write_bytes
from ttt_mc.assembly.from_config import env_from_config, mae_from_config, policy_from_config
from ttt_mc.devices import resolve_device
from ttt_mc.envs.factory import ENV_OPTIONS
from ttt_mc.evaluation.recording import EpisodeRecorder
from ttt_mc.models import MaskedAutoencoderViT
from ttt_mc.rollout.episodes import ScriptedPolicy, run_episodes
from ttt_mc.ttt import DeploymentTTT

MODEL_KEYS = ("actor", "critic", "mae")


def model_state(checkpoint: Path) -> dict:
    """The model parts of a training checkpoint: ``actor``, ``critic`` and ``mae`` state dicts (``mae`` None
    for the oracle)."""
    if not checkpoint.is_file():
        raise FileNotFoundError(f"no checkpoint at {checkpoint}")
    try:
        state = torch.load(checkpoint, map_location="cpu", weights_only=False)
    except Exception as error:  # torn or foreign file: say which and why
        raise ValueError(f"{checkpoint} is not a readable checkpoint ({error})") from error
    missing = [key for key in MODEL_KEYS if not isinstance(state, dict) or key not in state]
    if missing:
        raise ValueError(f"{checkpoint} lacks {missing}: expected a ttt_mc training checkpoint")
    return {key: state[key] for key in MODEL_KEYS}


def evaluation_config(cfg: DictConfig, settings: DictConfig) -> DictConfig:
    """The run's config with the evaluation's env count, render workers and seed."""
    cfg = cfg.copy()
    with open_dict(cfg):
        cfg.scale.num_envs = settings.num_envs
        cfg.scale.num_workers = settings.num_workers
        cfg.seed = settings.seed
    return cfg


def trained_policy(cfg: DictConfig, env: EnvBase, state: dict, device: torch.device):
    """The run's rollout policy with its trained weights, and its MAE (None for the oracle)."""
    mae, _ = mae_from_config(cfg, device)
    if mae is not None:
        mae.load_state_dict(state["mae"])
        mae.eval()
    policy = policy_from_config(cfg, env, mae, device)
    policy.actor.load_state_dict(state["actor"])
    policy.critic.load_state_dict(state["critic"])
    if device.type == "cpu":
        return policy.rollout_policy, mae
    return lambda td: policy.rollout_policy(td.to(device)).to(env.device), mae


def deployment_adapter(settings: DictConfig, mae: MaskedAutoencoderViT | None, autocast: bool) -> DeploymentTTT | None:
    adapt = settings.adapt
    if str(adapt.mode) == "off":
        return None
    if mae is None:
        raise ValueError(f"adapt={adapt.mode} needs a pixel policy with an encoder; this run's method has none")
    return DeploymentTTT(
        mae,
        str(adapt.mode),
        settings.num_envs,
        every=adapt.every,
        window=adapt.window,
        steps=adapt.steps,
        batch_size=adapt.batch_size,
        mask_ratio=adapt.mask_ratio,
        optimizer=adapt.optimizer,
        lr=adapt.lr,
        autocast=autocast,
        seed=settings.seed,
    )


def shift_label(shift: Mapping[str, object] | None) -> str:
    """The scene overrides an evaluation ran under, as one label: ``lighting=dim``; ``none`` for the run's scene.

    Env options that are not scene changes (``episode_length``) are left out."""
    scene = sorted((key, value) for key, value in (shift or {}).items() if key not in ENV_OPTIONS)
    return ",".join(f"{key}={value}" for key, value in scene) or "none"


def evaluate(
    cfg: DictConfig,
    settings: DictConfig,
    out: Path,
    name: str,
    checkpoint: Path | None,
    shift: Mapping[str, object] | None = None,
) -> dict:
    """Run ``settings.episodes`` episodes; write ``out/<name>.csv``, ``.json`` (returned) and ``.gif``.

    ``shift``: the scene overrides ``cfg`` already carries on top of the run's own scene; the summary names them
    (``shift``), so that results can be grouped by condition.
    """
    torch.set_num_threads(settings.threads)
    cfg = evaluation_config(cfg, settings)
    device = resolve_device(settings.device)
    state = model_state(checkpoint) if settings.policy == "trained" else None
    env = env_from_config(cfg, num_envs=cfg.scale.num_envs, seed=cfg.seed)
    try:
        if state is None:
            policy, adapter = ScriptedPolicy(env), None
        else:
            policy, mae = trained_policy(cfg, env, state, device)
            adapter = deployment_adapter(settings, mae, cfg.autocast)
        recorder = EpisodeRecorder(env, settings.gif.size, settings.gif.stride) if settings.gif.enabled else None
        results = run_episodes(
            env,
            policy,
            settings.episodes,
            deterministic=settings.deterministic,
            adapter=adapter,
            synchronous=str(settings.adapt.mode) == "episodic",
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
        "task_config": OmegaConf.to_container(cfg.task, resolve=True),
        "shift": shift_label(shift),
        "checkpoint": None if checkpoint is None else str(checkpoint),
        "deterministic": bool(settings.deterministic),
        "seed": settings.seed,
        "num_envs": settings.num_envs,
        "adapt": OmegaConf.to_container(settings.adapt, resolve=True),
        "adapt_updates": 0 if adapter is None else len(adapter.losses),
        "adapt_loss_mean": None if adapter is None or not adapter.losses else float(np.mean(adapter.losses)),
        **results.summary(),
    }
    json_path = out / f"{name}.json"
    files.append(json_path)
    summary["files"] = [str(path) for path in files]
    atomic_write_bytes(json_path, (json.dumps(summary, indent=2) + "\n").encode())
    return summary
