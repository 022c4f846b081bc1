"""The probe study: collect frames, encode them with each encoder, fit ridge read-outs, print the table.

What it measures and why: ``python -m ttt_mc.probe`` (``probe/__main__.py``) and ``docs/probe.md``.
"""

from __future__ import annotations

import torch

from ttt_mc.envs import make_env
from ttt_mc.models import MaskedAutoencoderViT, build_mae
from ttt_mc.models.mae import SIZES
from ttt_mc.probe.alignment import AlignmentTrace, aligned_test_features
from ttt_mc.probe.augmented import augmented_fit_features, augmented_row, with_views
from ttt_mc.probe.encoders import TTTTrace, adapted_copy, run_weights, with_weights
from ttt_mc.probe.features import FEATURES, encoder_features, pixel_features
from ttt_mc.probe.frames import ProbeFrames, collect_probe_frames
from ttt_mc.probe.results import ProbeResult, ProbeScores, write_probe_json
from ttt_mc.probe.ridge import RidgeProbe, fit_ridge, r2_score
from ttt_mc.probe.settings import MIN_FRAMES, ProbeConfig, probe_target, scene_options

VALIDATION_ENV_FRACTION = 0.25  # the last quarter of the fitting envs choose the ridge penalty
RANDOM_INIT = "random init"  # the row of the untrained encoder


def packaged_row(cfg: ProbeConfig) -> str:
    """The packaged encoder's row name (its checkpoint), by which the transfer probe finds its plain read-outs."""
    return str(cfg.encoder.checkpoint)


def frames_for(cfg: ProbeConfig, frame_count: int, seed: int, shifted: bool = False) -> ProbeFrames:
    """Probe frames of ``frame_count`` (the same episodes for one ``seed``), in the shifted scene where ``shifted``."""
    env = make_env(
        cfg.task.name,
        num_envs=cfg.num_envs,
        image_size=cfg.image_size,
        seed=seed,
        episode_length=cfg.episode_length,
        **scene_options(cfg, shifted),
    )
    try:
        return collect_probe_frames(env, frame_count, cfg.scripted_prob, cfg.every, probe_target(cfg), seed)
    finally:
        env.close()


def _split_score(
    x: dict[str, torch.Tensor], y: dict[str, torch.Tensor], masks: dict[str, torch.Tensor]
) -> tuple[RidgeProbe, torch.Tensor] | None:
    """Fit on masks["fit"], choose the penalty on masks["val"]: (probe, R^2 per column on masks["test"]).

    None when a split has fewer than ``MIN_FRAMES`` selected frames (e.g. the object is rarely in view).
    """
    if any(int(m.sum()) < MIN_FRAMES for m in masks.values()):
        return None
    probe = fit_ridge(x["fit"][masks["fit"]], y["fit"][masks["fit"]], x["val"][masks["val"]], y["val"][masks["val"]])
    return probe, r2_score(probe.predict(x["test"][masks["test"]]), y["test"][masks["test"]])


def probe_scores(features: dict[str, torch.Tensor], frames: dict[str, ProbeFrames]) -> ProbeScores:
    """Scores of one feature array per split (keys ``fit``, ``val``, ``test``)."""
    every = {split: torch.ones(len(f), dtype=torch.bool) for split, f in frames.items()}
    visible = {split: f.in_view[:, 0] > 0.5 for split, f in frames.items()}
    view_probe, view_r2 = _split_score(features, {s: f.in_view for s, f in frames.items()}, every)
    predicted = view_probe.predict(features["test"])[:, 0] > 0.5
    accuracy = (predicted == visible["test"]).double().mean().item()
    uv = _split_score(features, {s: f.target_uv for s, f in frames.items()}, visible)
    _, state_r2 = _split_score(features, {s: f.task_state for s, f in frames.items()}, every)
    u_r2, v_r2 = (float("nan"), float("nan")) if uv is None else uv[1].tolist()
    return ProbeScores(accuracy, view_r2.item(), u_r2, v_r2, state_r2.mean().item())


def transfer_scores(
    cfg: ProbeConfig,
    frames: dict[str, ProbeFrames],
    plain_features: dict[str, dict[str, dict[str, torch.Tensor]]],
    encoders: dict[str, MaskedAutoencoderViT],
    augmented: dict[str, dict[str, torch.Tensor]],
) -> tuple[dict[tuple[str, str], ProbeScores], ProbeFrames, TTTTrace | None, AlignmentTrace]:
    """Read-outs fitted on the task's scene (each encoder's ``plain_features`` of the fitting splits), scored on
    ``transfer``'s (the same episodes, shifted): what a policy head fitted before a shift reads after it. The TTT
    row adapts the packaged encoder on shifted fitting frames and feeds its shifted features to the packaged
    encoder's read-out, as deployment-time TTT feeds the policy's head; the alignment rows (cls only) feed it the
    shifted cls aligned to the plain fitting frames' moments (:mod:`ttt_mc.probe.alignment`), as ``adapt=align``
    does; the augmented rows (cls) are the packaged encoder's read-outs fitted with ``augmented``'s views
    (:mod:`ttt_mc.probe.augmented`)."""
    adapt_frames = frames_for(cfg, cfg.frames, seed=cfg.seed + 1, shifted=True)
    shifted_test = frames_for(cfg, cfg.test_frames, seed=cfg.seed + 2, shifted=True)
    packaged = packaged_row(cfg)
    adapted, trace = adapted_copy(encoders[packaged], adapt_frames.pixels, cfg.ttt, cfg.autocast)
    scoring = {packaged: (packaged, encoders[packaged]), RANDOM_INIT: (RANDOM_INIT, encoders[RANDOM_INIT])}
    if trace is not None:
        scoring[f"{packaged} + {cfg.ttt.rounds} TTT rounds on the shifted frames"] = (packaged, adapted)
    scored = {"fit": frames["fit"], "val": frames["val"], "test": shifted_test}
    table, shifted_test_features = {}, {}
    for name, (fitted, mae) in scoring.items():
        feats = {split: plain_features[fitted][split] for split in ("fit", "val")}
        feats["test"] = shifted_test_features[name] = encoder_features(
            mae.encoder, shifted_test.pixels, autocast=cfg.autocast
        )
        for feature in FEATURES:
            table[name, feature] = probe_scores({split: f[feature] for split, f in feats.items()}, scored)
    shifted_cls = shifted_test_features[packaged]["cls"]
    for augment, fits in augmented.items():
        table[augmented_row(packaged, augment), "cls"] = probe_scores({**fits, "test": shifted_cls}, with_views(scored))
    plain_pixels = torch.cat([frames["fit"].pixels, frames["val"].pixels])
    aligned, alignment = aligned_test_features(
        encoders[packaged].encoder,
        plain_pixels,
        adapt_frames.pixels,
        shifted_test.pixels,
        cfg.ttt,
        cfg.autocast,
        cfg.seed,
    )
    for variant, test_cls in aligned.items():
        feats = {split: plain_features[packaged][split]["cls"] for split in ("fit", "val")}
        name = f"{packaged} + feature alignment ({variant}) to the plain frames' moments"
        table[name, "cls"] = probe_scores({**feats, "test": test_cls}, scored)
    return table, shifted_test, trace, alignment


def run(cfg: ProbeConfig) -> dict[tuple[str, str], ProbeScores]:
    """Collect frames, build the encoders (packaged, random, packaged after TTT where ``ttt.rounds`` > 0, the run's
    where ``run`` is set), probe each feature and the raw pixels (and the packaged cls read-out fitted with each of
    ``augments``' views); print and return the table, and write it to ``json`` where set
    (:mod:`ttt_mc.probe.results`; the transfer rows prefixed ``transfer:`` in the return). Callable without Hydra:
    ``run(typed_config(ProbeConfig, composed))``."""
    if cfg.threads is not None:
        torch.set_num_threads(int(cfg.threads))
    scene_options(cfg, shifted=True)  # a wrong scene or target fails before any work
    probe_target(cfg)
    trained = None if cfg.run is None else run_weights(cfg.run)
    fitting = frames_for(cfg, cfg.frames, seed=cfg.seed + 1)
    is_val = fitting.env_index >= round(cfg.num_envs * (1 - VALIDATION_ENV_FRACTION))
    frames = {
        "fit": fitting.subset(~is_val),
        "val": fitting.subset(is_val),
        "test": frames_for(cfg, cfg.test_frames, seed=cfg.seed + 2),
    }
    enc = cfg.encoder
    packaged = build_mae(enc.name, enc.checkpoint, img_size=cfg.image_size)
    torch.manual_seed(cfg.seed)
    random_init = build_mae(enc.name, None, img_size=cfg.image_size)
    adapted, trace = adapted_copy(packaged, fitting.pixels, cfg.ttt, cfg.autocast)
    packaged_name = packaged_row(cfg)
    encoders = {packaged_name: packaged, RANDOM_INIT: random_init}
    if trace is not None:  # ttt.rounds=0: no TTT row
        encoders[f"{packaged_name} + {cfg.ttt.rounds} TTT rounds"] = adapted
    if trained is not None:
        weights, name = trained
        encoders[name] = with_weights(packaged, weights, cfg.run)
    table, features = {}, {}
    for name, mae in encoders.items():
        feats = {split: encoder_features(mae.encoder, f.pixels, autocast=cfg.autocast) for split, f in frames.items()}
        features[name] = feats  # the transfer read-outs are fitted on these
        for feature in FEATURES:
            table[name, feature] = probe_scores({s: v[feature] for s, v in feats.items()}, frames)
    packaged_cls = {split: feats["cls"] for split, feats in features[packaged_name].items()}
    augmented = augmented_fit_features(cfg, packaged.encoder, frames, packaged_cls)
    for augment, fits in augmented.items():
        scores = probe_scores({**fits, "test": packaged_cls["test"]}, with_views(frames))
        table[augmented_row(packaged_name, augment), "cls"] = scores
    grid = cfg.pixel_grid
    table["raw pixels", f"{grid}x{grid} mean"] = probe_scores(
        {split: pixel_features(f.pixels, grid) for split, f in frames.items()}, frames
    )
    print_table(table, frames["test"], cfg)
    if trace is not None:
        print(trace.line(cfg.ttt.rounds))
    transfer = {}
    if cfg.transfer:
        transfer, shifted_test, shifted_trace, alignment = transfer_scores(cfg, frames, features, encoders, augmented)
        print_table(transfer, shifted_test, cfg, shifted=True)
        if shifted_trace is not None:
            print(shifted_trace.line(cfg.ttt.rounds))
        print(alignment.line())
    if cfg.json is not None:
        result = ProbeResult(
            cfg.task.name, probe_target(cfg), cfg.image_size, scene_options(cfg), dict(cfg.transfer), table, transfer
        )
        print(f"written: {write_probe_json(cfg.json, result)}")
    return table | {(f"transfer: {name}", feature): scores for (name, feature), scores in transfer.items()}


def target_size_line(frames: ProbeFrames, image_size: int, patch_size: int, target: str) -> str:
    """How big the ``target`` is where it is in view: its projected diameter (of its bounding sphere) in pixels
    and in patches (median and the 10th-90th percentiles), what a patch token has to carry of it."""
    visible = frames.in_view[:, 0] > 0.5
    if not visible.any():
        return f"{target} never in view in the test frames"
    pixels = frames.target_diameter[visible, 0].double() * image_size
    low, median, high = torch.quantile(pixels, torch.tensor([0.1, 0.5, 0.9], dtype=torch.float64)).tolist()
    return (
        f"{target}'s projected diameter where in view: median {median:.1f} px = {median / patch_size:.2f} patches "
        f"of {patch_size} px (10-90 %: {low:.1f}-{high:.1f} px; of its bounding sphere)"
    )


def _scene_line(options: dict) -> str:
    """The scene options that change the task's scene (None keeps the plain one), as ``key=value, ...``."""
    return ", ".join(f"{key}={value}" for key, value in options.items() if value is not None)


def print_table(
    table: dict[tuple[str, str], ProbeScores], test: ProbeFrames, cfg: ProbeConfig, shifted: bool = False
) -> None:
    share, target = test.in_view.mean().item(), probe_target(cfg)
    scene, fitted = (_scene_line(scene_options(cfg, scene_shifted)) for scene_shifted in (shifted, False))
    fitted = fitted or "the plain scene"
    print(
        f"{cfg.task.name}{f' ({scene})' * bool(scene)}, {cfg.image_size} px: {len(test)} test frames, "
        f"{target} in view in {share:.0%} (majority-class accuracy {max(share, 1 - share):.2f}); R^2 on the test frames"
        + (f", read-outs fitted on {fitted}" if shifted else "")
    )
    print(target_size_line(test, cfg.image_size, SIZES[cfg.encoder.name].patch_size, target))
    print(
        f"| encoder | feature | in view: accuracy | in view: R^2 | {target} u: R^2 | {target} v: R^2 "
        "| task state: R^2 |"
    )
    print("|---|---|---|---|---|---|---|")
    for (name, feature), s in table.items():
        print(
            f"| {name} | {feature} | {s.in_view_accuracy:.2f} | {s.in_view_r2:.2f} | {s.u_r2:.2f} | {s.v_r2:.2f} "
            f"| {s.task_state_r2:.2f} |"
        )
