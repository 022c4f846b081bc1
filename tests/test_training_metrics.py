"""What a run records: PPO diagnostics, the deterministic evaluation, reward terms, the TorchRL logger, curves.png."""

from __future__ import annotations

import csv
import math

import pytest
import torch
from hydra import compose, initialize_config_dir
from tensordict import TensorDict

from ttt_mc._paths import config_dir
from ttt_mc.assembly.builders import build_env, build_policy
from ttt_mc.assembly.config import TrainConfig, validate_config
from ttt_mc.training import train
from ttt_mc.training.curves import curves_figure
from ttt_mc.training.metrics import reward_term_means, unstable_resets
from ttt_mc.training.ppo import evaluate_policy

TINY = [
    "task=franka_reach",
    "method=oracle",
    "scale.num_envs=2",
    "scale.horizon=4",
    "scale.num_workers=1",
    "scale.threads=1",  # the suite's two workers share two cores: one thread each
    "scale.physics_threads=1",
    "perf=exact",  # the compiled encoder's start-up is not what these tests check (test_fast_path.py)
    "scale.iterations=3",
    "scale.checkpoint_every=3",
    "progress=false",
]


def tiny_cfg(*overrides: str) -> TrainConfig:
    with initialize_config_dir(str(config_dir()), version_base=None):
        return validate_config(compose("config", overrides=[*TINY, *overrides]))


def read_metrics(run_dir) -> list[dict]:
    with open(run_dir / "metrics.csv", newline="") as f:
        return list(csv.DictReader(f))


def test_diagnostics_are_measured_before_each_step(tmp_path):
    """One epoch of one minibatch: the only PPO step sees the collecting policy, so KL and clipping are zero."""
    rows = train(tiny_cfg("ppo.epochs=1", "ppo.minibatches=1", "eval.every=0", "logger=none"), tmp_path)
    for row in rows:
        assert row["kl_approx"] == pytest.approx(0.0, abs=1e-6) and row["clip_fraction"] == 0.0
        assert row["explained_variance"] <= 1.0
    # 9 joint targets, log std 0 at the start: the entropy of a unit Gaussian, 9 * log(2 pi e) / 2
    assert rows[0]["entropy"] == pytest.approx(4.5 * math.log(2 * math.pi * math.e), rel=1e-3)


def test_more_epochs_move_the_policy_away_from_the_collecting_one(tmp_path):
    rows = train(tiny_cfg("ppo.epochs=8", "ppo.minibatches=2", "eval.every=0", "logger=none"), tmp_path)
    assert any(row["kl_approx"] != 0.0 for row in rows) and all(0.0 <= row["clip_fraction"] <= 1.0 for row in rows)


def test_evaluation_columns_every_eval_every_iterations_and_the_logger_gets_the_rows(tmp_path):
    train(tiny_cfg("eval.every=2", "eval.episodes=2", "task.env.episode_length=5", "logger=csv"), tmp_path)
    rows = read_metrics(tmp_path)
    evaluated = [row["iteration"] for row in rows if row["eval_success_rate"] != ""]
    assert evaluated == ["2", "3"], "every 2 iterations and after the last"
    short = train(tiny_cfg("eval.every=4", "logger=none"), tmp_path / "short")
    assert all(row["eval_success_rate"] == "" for row in short), "a run shorter than eval.every is not evaluated"
    assert all(0.0 <= float(row["eval_success_rate"]) <= 1.0 for row in rows if row["iteration"] in evaluated)
    assert {"kl_approx", "clip_fraction", "entropy", "explained_variance", "collect_s", "eval_s"} <= set(rows[0])
    scalars = tmp_path / "logs" / "scalars"
    assert len((scalars / "kl_approx.csv").read_text().splitlines()) == 3
    assert len((scalars / "eval_return.csv").read_text().splitlines()) == 2


def test_evaluation_is_repeatable_and_leaves_the_training_random_stream_alone():
    env = build_env("franka_reach", num_envs=2, image_size=32, pixels=False, seed=3, num_workers=1)
    policy = build_policy(env, None, embed_dim=8, hidden_sizes=[16], init_log_std=0.0, autocast=False, device="cpu")
    start = env.base_env.get_state()
    try:
        rng = torch.get_rng_state()
        first = evaluate_policy(env, policy.rollout_policy, episodes=2, start=start)
        assert torch.equal(torch.get_rng_state(), rng)
        env.rollout(7, break_when_any_done=False)  # whatever happens to the env in between,
        torch.manual_seed(123)  # and another random stream: mean actions do not sample
        second = evaluate_policy(env, policy.rollout_policy, episodes=2, start=start)
    finally:
        env.close()
    assert first == second


def test_reward_terms_and_unstable_resets_are_logged_when_the_env_writes_them():
    batch = TensorDict(
        {
            "next": {
                "reward": torch.ones(2, 3, 1),
                "reward_terms": {"distance": torch.full((2, 3, 1), -2.0), "action": torch.zeros(2, 3, 1)},
                "unstable": torch.tensor([[[True], [False], [False]], [[False], [False], [True]]]),
            }
        },
        batch_size=[2, 3],
    )
    assert reward_term_means(batch) == {"reward/action": 0.0, "reward/distance": -2.0}
    assert unstable_resets(batch) == {"unstable_resets": 2}
    plain = batch.exclude(("next", "reward_terms"), ("next", "unstable"))
    assert reward_term_means(plain) == {} and unstable_resets(plain) == {}


def test_curves_show_steps_in_millions_on_ticks_that_do_not_collide():
    rows = [
        {"frames": 1024 * i, "success_rate": 0.0, "episode_return": float(i), "eval_success_rate": ""}
        for i in range(1, 700)
    ]
    fig = curves_figure(rows, "franka_reach / ttt")
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    for ax in fig.axes:
        assert "millions" in ax.get_xlabel()
        labels = [label for label in ax.get_xticklabels() if label.get_text() and label.get_visible()]
        lo, hi = ax.get_xlim()
        shown = [label for label in labels if lo <= label.get_position()[0] <= hi]
        assert 3 <= len(shown) <= 7
        assert all(float(label.get_text()) <= 0.8 for label in shown), [label.get_text() for label in shown]
        boxes = [label.get_window_extent(renderer) for label in shown]
        assert not any(a.overlaps(b) for a, b in zip(boxes, boxes[1:], strict=False)), "tick labels collide"
