"""The PPO loop of TTT-MC, readable top to bottom (CleanRL style, TorchRL parts).

One iteration: collect ``num_envs x horizon`` steps with TorchRL's ``Collector`` (the ViT runs once per step and
its CLS feature, or its patch tokens, is cached in the batch) -> GAE once -> ``epochs x minibatches`` ClipPPOLoss
steps with PixMC's cosine learning rate (:func:`ppo_update`) -> the TTT hook (every K iterations, encoder-only masked
reconstruction on the pixels of the replay buffer) -> every ``eval.every`` iterations a deterministic
evaluation on a separate env -> metrics row, checkpoint (:class:`TrainState`) and, for a ViT policy reading the cls
feature, that feature's moments over the last ``feature_moments_frames`` frames collected (for ``adapt=align``).
The defaults are PixMC's (docs/pixmc_spec.md §3); see ``conf/config.yaml``.
"""

from __future__ import annotations

import gc
import math
import random
import sys
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModule
from torchrl._utils import timeit
from torchrl.collectors import Collector
from torchrl.data import TensorDictReplayBuffer
from torchrl.envs import TransformedEnv
from torchrl.objectives import ClipPPOLoss
from torchrl.objectives.value import GAE
from tqdm import tqdm

from ttt_mc.align import FeatureWindow
from ttt_mc.assembly.builders import (
    AUGMENTED_FEATURE_KEY,
    PolicyModules,
    build_buffer,
    build_collector,
    build_logger,
    collection_policy,
    warm_up_decoder_if_missing,
)
from ttt_mc.assembly.config import TrainConfig, total_iterations
from ttt_mc.assembly.from_config import (
    augmentation_from_config,
    check_frozen_encoder,
    env_from_config,
    frozen_encoder_fingerprint,
    loss_from_config,
    mae_from_config,
    policy_from_config,
    ttt_hook_from_config,
)
from ttt_mc.assembly.run_dir import FROZEN_ENCODER, RunDir
from ttt_mc.augment import Augmentation
from ttt_mc.devices import resolve_device, set_torch_threads
from ttt_mc.models import MaskedAutoencoderViT
from ttt_mc.rollout.episodes import run_episodes
from ttt_mc.training.consistency import AugmentedPPOLoss, ConsistencyWeights
from ttt_mc.training.curves import CurvesPlot
from ttt_mc.training.interrupt import StopOnSignal, TrainingInterrupted
from ttt_mc.training.metrics import iteration_row, log_row, progress_postfix
from ttt_mc.training.state import TrainState
from ttt_mc.ttt import TTTHook

EVAL_SEED_OFFSET = 1_000_003  # the evaluation env's episodes never repeat the training env's
TRAINING_PHASES = ("collect_s", "update_s", "ttt_s")  # wall_time_s and fps count these
TIMED_PHASES = (*TRAINING_PHASES, "eval_s")
PPO_STATS = ("loss_objective", "loss_critic", "kl_approx", "clip_fraction", "entropy", "explained_variance")


class TrainingDiverged(RuntimeError):
    """A non-finite PPO loss: training stops and the last good checkpoint is kept."""


def cosine_lr(lr0: float, iteration: float, max_iterations: int) -> float:
    """PixMC's schedule, set every epoch: lr0 * 0.5 * (1 + cos(pi * (iter + epoch/epochs) / max_iter))."""
    return lr0 * 0.5 * (1.0 + math.cos(math.pi * iteration / max_iterations))


def add_next_features(batch: TensorDictBase, extractor: TensorDictModule) -> None:
    """Fill ``("next", "image_feature")`` for GAE without re-encoding the whole batch.

    Inside a trajectory the next observation is the following step's observation, whose feature is already
    cached; only the last step of the batch and episode ends (where the env was reset) need the ViT.
    """
    features = batch["image_feature"]
    next_features = torch.cat([features[:, 1:], torch.zeros_like(features[:, :1])], dim=1)
    needs_encoding = batch["next", "done"].squeeze(-1).clone()
    needs_encoding[:, -1] = True
    pixels = batch["next", "pixels"][needs_encoding]
    next_features[needs_encoding] = extractor.module(pixels)
    batch["next", "image_feature"] = next_features


def normalize_advantage(batch: TensorDictBase) -> None:
    """Advantages normalised over the whole batch (MVP), not per minibatch."""
    advantage = batch["advantage"]
    batch["advantage"] = (advantage - advantage.mean()) / (advantage.std() + 1e-8)


def seed_everything(seed: int) -> None:
    random.seed(seed)
    np.random.seed(seed)
    torch.manual_seed(seed)


def compute_advantages(
    batch: TensorDictBase, gae: GAE, extractor: TensorDictModule | None, *, timeout_is_terminal: bool
) -> TensorDictBase:
    """GAE once per iteration on the [N, T] batch, normalised; returns the batch without next-step pixels."""
    if timeout_is_terminal:  # PixMC does not bootstrap on timeouts
        batch["next", "terminated"] = batch["next", "done"].clone()
    if extractor is not None:
        add_next_features(batch, extractor)
        batch = batch.exclude(("next", "pixels"))
    with torch.no_grad():
        gae(batch)
    normalize_advantage(batch)
    return batch


def ppo_update(
    minibatches: Callable[[], Iterable[TensorDictBase]],
    loss_module: ClipPPOLoss,
    optimizer: torch.optim.Optimizer,
    *,
    epochs: int,
    lr_at: Callable[[int], float],
    max_grad_norm: float,
    iteration: int,
    lean: bool = False,
    extra_losses: tuple[str, ...] = (),
) -> dict[str, float]:
    """``epochs`` passes of clipped-PPO steps over ``minibatches()``; means of losses and diagnostics.

    ``extra_losses``: further loss terms the loss module returns (an augmentation's consistency terms), added to
    PPO's and logged beside its diagnostics.

    ``lr_at(epoch)`` is the learning rate of each epoch. A non-finite loss raises :class:`TrainingDiverged`
    before the optimizer takes the step, so the parameters stay finite. ``lean`` (``perf=fast``): the same steps
    with less work around each: gradients clipped by one foreach kernel over a parameter list made once, and the
    diagnostics summed as tensors and read once (the exact path reads each of them every step).
    """
    parameters = list(loss_module.parameters())
    stats = (*PPO_STATS, *extra_losses)
    sums = torch.zeros(len(stats)) if lean else dict.fromkeys(stats, 0.0)
    steps = 0
    for epoch in range(epochs):
        lr = lr_at(epoch)
        for group in optimizer.param_groups:
            group["lr"] = lr
        for minibatch in minibatches():
            losses = loss_module(minibatch)
            loss = losses["loss_objective"] + losses["loss_critic"] + losses["loss_entropy"]
            for name in extra_losses:
                loss = loss + losses[name]
            if not torch.isfinite(loss):
                raise TrainingDiverged(
                    f"non-finite PPO loss ({loss.item()}) at iteration {iteration}, epoch {epoch + 1}; "
                    "training stopped, the last good checkpoint is kept"
                )
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            torch.nn.utils.clip_grad_norm_(parameters, max_grad_norm, foreach=True if lean else None)
            optimizer.step()
            if lean:
                sums += torch.stack([losses[name].detach().float().mean() for name in stats])
            else:
                for name in stats:
                    sums[name] += losses[name].detach().float().mean().item()
            steps += 1
    means = (
        dict(zip(stats, (sums / steps).tolist(), strict=True))
        if lean
        else {name: total / steps for name, total in sums.items()}
    )
    return {**means, "lr": lr}


def sequential_minibatches(
    batch: TensorDictBase, minibatches: int, keep_pixels: bool = False
) -> Callable[[], list[TensorDictBase]]:
    """The minibatches the buffer's sampler reads (``minibatches`` consecutive slices of ``batch``, in order),
    sliced once as views, without the keys the loss does not read (the fast path's source); ``keep_pixels``: the
    loss reads the pixels (the ConvNet)."""
    lean = batch.exclude("next") if keep_pixels else batch.exclude("pixels", "next")
    size = len(lean) // minibatches
    slices = [lean[index * size : (index + 1) * size] for index in range(minibatches)]
    return lambda: slices


def evaluation_due(iteration: int, every: int, iterations: int) -> bool:
    """Every ``every`` iterations and after the last one; a run shorter than ``every`` is not evaluated."""
    return iteration % every == 0 or (iteration == iterations and iteration > every)


def evaluate_policy(env: TransformedEnv, policy: TensorDictModule, *, episodes: int, start: dict) -> dict[str, float]:
    """Mean-action episodes on ``env``, started each time from the same env state ``start`` (physics and
    generator), so an evaluation depends on the policy alone and a resumed run evaluates as the original did.

    Runs under a forked torch generator, so evaluating does not change the training run's random stream.
    """
    with torch.random.fork_rng(devices=[]):
        env.base_env.set_state(start)
        results = run_episodes(env, policy, episodes, deterministic=True)
    return {"eval_success_rate": results.success_rate, "eval_return": results.mean_return}


def encoder_compile_mode(cfg: TrainConfig) -> str | None:
    """How ``perf=fast`` compiles the encoder: weights frozen in where they never change (MVP), read live where TTT
    changes them; None on the exact path and without an encoder."""
    if not cfg.fast or not cfg.method.pixels or cfg.method.convnet is not None:
        return None
    return "frozen" if cfg.method.ttt is None else "live"


def perf_line(cfg: TrainConfig) -> str:
    """The start-of-run line that says which path trains."""
    if not cfg.fast:
        return "perf=exact: the reference path"
    parts = ["lean PPO steps"]
    mode = encoder_compile_mode(cfg)
    if mode is not None:
        weights = "weights frozen in" if mode == "frozen" else "live weights"
        parts.append(f"encoder compiled by TorchInductor ({weights})")
    return "perf=fast: " + ", ".join(parts) + " (perf=exact: the reference path)"


@dataclass
class Training:
    """What one run is made of, built from the config by :func:`build_training`."""

    env: TransformedEnv
    eval_env: TransformedEnv | None
    eval_start: dict | None  # the evaluation env's state at construction; every evaluation starts from it
    mae: MaskedAutoencoderViT | None
    policy: PolicyModules
    loss_module: ClipPPOLoss | AugmentedPPOLoss
    gae: GAE
    optimizer: torch.optim.Optimizer
    lr0: float
    buffer: TensorDictReplayBuffer
    ttt: TTTHook | None
    collector: Collector
    features: FeatureWindow | None  # the last collected cls features, whose moments go beside each checkpoint

    def close(self) -> None:
        self.collector.shutdown()
        if self.eval_env is not None:
            self.eval_env.close()


def build_training(cfg: TrainConfig, device: torch.device, *, fresh: bool) -> Training:
    """The config read once, into the explicit arguments of the builders; models first, so a bad encoder name
    or checkpoint fails before any environment starts. ``fresh``: a new run (decoder warm-up if needed)."""
    ppo, ttt, pixels = cfg.ppo, cfg.method.ttt, cfg.method.pixels
    mae, mae_info = mae_from_config(cfg, device)

    def env_for(num_envs: int, seed: int) -> TransformedEnv:
        return env_from_config(cfg, num_envs=num_envs, seed=seed)

    env = env_for(cfg.scale.num_envs, cfg.seed)
    if ttt is not None and fresh:
        warm_up_decoder_if_missing(
            mae, mae_info, env, frames=ttt.decoder_warmup_frames, steps=ttt.decoder_warmup_steps, autocast=cfg.autocast
        )
    eval_envs = min(cfg.eval.episodes, cfg.scale.num_envs)
    sizes = (cfg.scale.num_envs, eval_envs) if cfg.eval.every else (cfg.scale.num_envs,)  # the encoder's batches
    policy = policy_from_config(cfg, env, mae, device, compile_encoder=encoder_compile_mode(cfg), compile_sizes=sizes)
    loss_module, gae = loss_from_config(cfg, policy)
    augmentation = augmentation_from_config(cfg)
    if augmentation is not None:
        loss_module = augmented_loss(cfg, loss_module, augmentation)
    lr0 = cfg.task.lr_pixels if pixels else cfg.task.lr_state
    frames_per_batch = cfg.scale.frames_per_batch
    buffer = build_buffer(frames_per_batch, ppo.minibatches, device)
    eval_env = env_for(eval_envs, cfg.seed + EVAL_SEED_OFFSET) if cfg.eval.every else None
    reads_cls = policy.feature_extractor is not None and ppo.image_feature == "cls"
    return Training(
        env=env,
        eval_env=eval_env,
        eval_start=None if eval_env is None else eval_env.base_env.get_state(),
        mae=mae,
        policy=policy,
        loss_module=loss_module,
        gae=gae,
        optimizer=torch.optim.Adam(loss_module.parameters(), lr=lr0, fused=True),  # one kernel, not one per tensor
        lr0=lr0,
        buffer=buffer,
        ttt=ttt_hook_from_config(cfg, mae, buffer),
        collector=build_collector(
            env, collection_policy(policy, augmentation), frames_per_batch=frames_per_batch, device=device
        ),
        features=FeatureWindow(cfg.feature_moments_frames) if reads_cls else None,
    )


def augmented_loss(cfg: TrainConfig, ppo: ClipPPOLoss, augmentation: Augmentation) -> AugmentedPPOLoss:
    """PPO with ``method.augment``'s consistency term: over the augmented feature cached at collection (the ViT),
    or over a fresh augmentation of each minibatch's pixels (the ConvNet)."""
    settings = cfg.method.augmentation
    weights = ConsistencyWeights(
        policy=settings.policy_weight,
        value=settings.value_weight,
        clean=settings.clean_weight,
        augmented=settings.augmented_weight,
    )
    consistency = settings.consistency_for(cfg.method.augment)
    if cfg.method.convnet is not None:
        return AugmentedPPOLoss(
            ppo,
            consistency=consistency,
            weights=weights,
            view_key="pixels",
            augmented_key="augmented_pixels",
            augmentation=augmentation,
        )
    return AugmentedPPOLoss(
        ppo, consistency=consistency, weights=weights, view_key="image_feature", augmented_key=AUGMENTED_FEATURE_KEY
    )


def train_iteration(t: Training, cfg: TrainConfig, state: TrainState, batches: Iterator, iterations: int) -> dict:
    """Collect, update, adapt (TTT), maybe evaluate: one iteration; returns its metrics row."""
    ppo = cfg.ppo

    def lr_at(epoch: int) -> float:
        if ppo.lr_schedule != "cos":
            return t.lr0
        return cosine_lr(t.lr0, state.iteration + epoch / ppo.epochs, iterations)

    timeit.erase()
    with timeit("collect_s"):
        batch = next(batches)
        state.episodes.record(batch)
        if t.features is not None:
            t.features.extend(batch["image_feature"].transpose(0, 1))  # time-major: the newest last
    with timeit("update_s"):
        extractor = t.policy.feature_extractor
        batch = compute_advantages(batch, t.gae, extractor, timeout_is_terminal=ppo.timeout_is_terminal)
        flat = batch.transpose(0, 1).reshape(-1)  # time-major, as MVP flattens its storage
        if t.ttt is not None or not cfg.fast:
            t.buffer.extend(flat)  # the TTT hook reads its pixels
        minibatches = sequential_minibatches(flat, ppo.minibatches, keep_pixels=cfg.method.convnet is not None)
        update = ppo_update(
            minibatches if cfg.fast else lambda: t.buffer,
            t.loss_module,
            t.optimizer,
            epochs=ppo.epochs,
            lr_at=lr_at,
            max_grad_norm=ppo.max_grad_norm,
            iteration=state.iteration + 1,
            lean=cfg.fast,
            extra_losses=getattr(t.loss_module, "extra_losses", ()),
        )
    with timeit("ttt_s"):
        if t.ttt is not None:
            t.ttt()
        t.collector.update_policy_weights_()
    state.iteration += 1
    state.frames += batch.numel()
    evaluation = {}
    if t.eval_env is not None and evaluation_due(state.iteration, cfg.eval.every, iterations):
        with timeit("eval_s"):
            policy, episodes = t.policy.rollout_policy, cfg.eval.episodes
            evaluation = evaluate_policy(t.eval_env, policy, episodes=episodes, start=t.eval_start)
    totals = timeit.todict(percall=False)
    timings = {name: totals.get(name, 0.0) for name in TIMED_PHASES}
    state.elapsed += sum(timings[name] for name in TRAINING_PHASES)  # evaluation is reported apart
    return iteration_row(
        iteration=state.iteration,
        frames=state.frames,
        elapsed=state.elapsed,
        timings=timings,
        batch=batch,
        episodes=state.episodes,
        ppo=update,
        ttt_loss=None if t.ttt is None else t.ttt.last_loss,
        evaluation=evaluation,
    )


def train(cfg: TrainConfig, run_dir: str | Path) -> list[dict]:
    """Train ``cfg.method`` on ``cfg.task``; write config, metrics, checkpoints and curves into ``run_dir``.

    ``cfg`` is the typed config that :func:`~ttt_mc.assembly.config.validate_config` reads from a composed Hydra
    config (the command line does so before a run folder exists). ``cfg.resume``: continue the run whose
    checkpoint is in ``run_dir``, exactly where it stopped. SIGINT or SIGTERM stop after the iteration in
    progress, checkpoint it and raise :class:`TrainingInterrupted`.
    """
    run, device, iterations = RunDir(run_dir), resolve_device(cfg.device), total_iterations(cfg)
    saved = run.load_checkpoint() if cfg.resume else None
    set_torch_threads(cfg.scale.threads, pixels=cfg.method.pixels, num_workers=cfg.scale.num_workers)
    seed_everything(cfg.seed)
    t = build_training(cfg, device, fresh=saved is None)
    frames_per_batch = cfg.scale.frames_per_batch
    if cfg.progress:
        print(perf_line(cfg), file=sys.stderr)
    progress = tqdm(total=iterations * frames_per_batch, unit="frames", disable=not cfg.progress)
    progress.set_description(f"{cfg.task.name}/{cfg.method.name}")
    logger, curves = None, CurvesPlot()
    try:
        logger = build_logger(cfg.logger, run.root, state=None if saved is None else saved.get("logger"))
        # MVP's encoder is not saved: the config rebuilds it; the checkpoint keeps the fingerprint of its weights
        frozen = frozen_encoder_fingerprint(cfg, t.mae) is not None
        modules = {"actor": t.policy.actor, "critic": t.policy.critic, "optimizer": t.optimizer}
        modules |= {"mae": None if frozen else t.mae, "ttt": t.ttt}
        state = TrainState(modules, t.env.base_env, t.collector, cfg.ppo.success_window, logger)
        if saved is None:
            run.save_config(cfg)
        else:
            if saved.get(FROZEN_ENCODER) is not None:
                check_frozen_encoder(cfg, t.mae, saved[FROZEN_ENCODER])
            state.load_state_dict(saved)  # after the collector is built: building it draws random numbers
        progress.update(state.frames)
        gc.collect()
        gc.freeze()  # what the run has built lives on: the collections at each checkpoint skip it (0.3 s -> ms)
        with StopOnSignal() as stop:
            batches = iter(t.collector)
            while state.iteration < iterations:
                row = train_iteration(t, cfg, state, batches, iterations)
                state.rows.append(row)
                run.save_metrics(state.rows)
                log_row(logger, row)
                progress.update(frames_per_batch)
                progress.set_postfix(progress_postfix(row))
                last = state.iteration == iterations
                stopping = stop.check()
                if stopping or last or state.iteration % cfg.scale.checkpoint_every == 0:
                    run.save_checkpoint({**state.state_dict(), FROZEN_ENCODER: frozen_encoder_fingerprint(cfg, t.mae)})
                    if t.features is not None:
                        run.save_feature_moments(t.features.moments().state_dict())
                    run.save_curves(curves.png(state.rows, f"{cfg.task.name} / {cfg.method.name}"))
                    gc.collect()  # reference cycles (plots, evaluation rollouts) outlive gen 0: free them here
                if stopping:
                    raise TrainingInterrupted(stopping, state.iteration, str(run.checkpoint), stop.reason)
    finally:
        gc.unfreeze()  # the run's objects are garbage once it returns (a grid runs the next in this process)
        progress.close()
        t.close()
        if logger is not None:
            logger.close()
    return state.rows
