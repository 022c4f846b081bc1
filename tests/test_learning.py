"""PPO learns: oracle PPO on FrankaReach, at a small preset, raises its episode return well above its start.

The other training tests check that PPO moves the policy; this one checks that it moves it the right way, so a
flipped advantage sign or a dropped policy loss fails the suite. About a minute of CPU time with 1 torch thread
(the wall time grows with what else runs on the machine).
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir

from ttt_mc._paths import config_dir
from ttt_mc.assembly.config import validate_config
from ttt_mc.training import train

LEARNING_PRESET = [
    "method=oracle",
    "task=franka_reach",
    "scale.num_envs=128",
    "scale.horizon=16",
    "scale.iterations=50",  # 102,400 steps, the cosine schedule over them
    "scale.checkpoint_every=50",
    "scale.num_workers=1",
    "scale.physics_threads=1",
    "scale.threads=1",
    "ppo.success_window=128",  # about the last episode of each env: the end of the run, not 19 iterations back
    "eval.every=0",
    "logger=none",
    "progress=false",
    "perf=fast",  # the default path: its lean PPO update must learn (the oracle has no encoder to compile)
]
# Measured at this preset: episode return, mean of the first 5 rows -> mean of the last 5; success of the last row.
# 128 envs x 16 steps rather than 64 x 32 (the same 2,048 steps an iteration, the same updates): MuJoCo Warp on the
# CPU pays a launch cost per step whatever the number of worlds (50 ms a step at 64, 56 at 128), so half the steps
# take half its time.
#   seed 0:  7.5 ->  82.1 (+74.6), success 14/128
#   seed 1:  8.7 ->  96.7 (+88.0), success 24/128
#   seed 2:  8.4 ->  92.4 (+84.0), success 18/128
#   seed 3:  8.8 -> 100.4 (+91.7), success 18/128
#   seed 4:  7.5 ->  80.0 (+72.5), success 12/128
#   seed 0, advantage sign flipped: 7.5 -> 2.0 (-5.6), success 0/128
MIN_RETURN_GAIN = 36.0  # half the smallest gain measured
MIN_FINAL_SUCCESS = 4 / 128  # the untrained policy succeeds in none of its episodes


def train_learning_preset(run_dir: Path, seed: int, *overrides: str) -> list[dict]:
    """Train the preset with ``seed`` (and ``overrides``) into ``run_dir``; its metrics rows, one per iteration."""
    with initialize_config_dir(str(config_dir()), version_base=None):
        cfg = compose("config", overrides=[*LEARNING_PRESET, f"seed={seed}", *overrides])
    return train(validate_config(cfg), run_dir)


def mean_return(rows: list[dict]) -> float:
    """Mean of the rows' episode returns (a row before the first finished episode has none: NaN)."""
    returns = [row["episode_return"] for row in rows if not math.isnan(row["episode_return"])]
    return sum(returns) / len(returns)


@pytest.mark.slow
@pytest.mark.parametrize("backend", ["mujoco", "warp"])
def test_oracle_ppo_raises_the_episode_return_on_franka_reach(tmp_path, backend):
    """On MuJoCo Warp too (warp's CPU device, float32): the same preset, the same bar (docs/warp.md: its cost)."""
    if backend == "warp":
        pytest.importorskip("mujoco_warp")
    rows = train_learning_preset(tmp_path, 0, f"sim.backend={backend}")
    start, end = mean_return(rows[:5]), mean_return(rows[-5:])
    curve = [round(row["episode_return"], 1) for row in rows]
    assert end - start >= MIN_RETURN_GAIN, f"episode return {start:.1f} -> {end:.1f}, per iteration: {curve}"
    assert rows[-1]["success_rate"] >= MIN_FINAL_SUCCESS, f"success rate {rows[-1]['success_rate']}, return {curve}"
