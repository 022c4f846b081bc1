"""Determinism and exact resume on the CPU (issue 10.1), for a state policy (oracle) and a pixel policy with TTT.

Every test compares learning curves: ``metrics.csv`` without its timing columns, as text (every float exactly).
Kills are real signals sent to ``python -m ttt_mc`` in a subprocess; the reference runs in this process.
"""

from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir

from ttt_mc._paths import config_dir
from ttt_mc.assembly.config import TrainConfig, validate_config
from ttt_mc.assembly.run_dir import RunDir
from ttt_mc.training import train
from ttt_mc.training.metrics import TIMING_COLUMNS

ITERATIONS = 6
TINY = [
    "task=franka_reach",
    "task.env.episode_length=5",  # several episodes end (and envs reset) inside 6 x 4 steps
    "encoder.checkpoint=null",  # a random-init ViT-Tiny (with its decoder, so TTT needs no warm-up)
    "scale.num_envs=2",
    "scale.horizon=4",
    "scale.image_size=32",
    "scale.num_workers=1",
    "scale.threads=1",  # the suite's two workers share two cores: one thread each
    "scale.physics_threads=1",
    "perf=exact",  # the compiled encoder's start-up is not what these tests check (test_fast_path.py)
    f"scale.iterations={ITERATIONS}",
    "scale.checkpoint_every=2",
    "ppo.epochs=2",
    "ppo.minibatches=2",
    "eval.every=3",
    "eval.episodes=2",
    "logger=none",
    "progress=false",
]
METHODS = {
    "oracle": ["method=oracle"],
    "ttt": ["method=ttt", "method.ttt.every_k=2", "method.ttt.steps=1", "method.ttt.batch_size=4"],
}


def tiny_cfg(method: str, *overrides: str) -> TrainConfig:
    with initialize_config_dir(str(config_dir()), version_base=None):
        return validate_config(compose("config", overrides=[*TINY, *METHODS[method], *overrides]))


def curve(run_dir: Path) -> list[dict]:
    """The learning curve of a run: every metrics.csv column but the timings."""
    with open(Path(run_dir) / "metrics.csv", newline="") as f:
        return [{k: v for k, v in row.items() if k not in TIMING_COLUMNS} for row in csv.DictReader(f)]


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> dict[str, list[dict]]:
    """One uninterrupted run per method, in this process."""
    curves = {}
    for method in METHODS:
        run_dir = tmp_path_factory.mktemp(f"reference_{method}")
        train(tiny_cfg(method), run_dir)
        curves[method] = curve(run_dir)
    return curves


def start_cli(method: str, run_dir: Path, *overrides: str) -> subprocess.Popen:
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    args = [*TINY, *METHODS[method], *overrides, f"hydra.run.dir={run_dir}"]
    return subprocess.Popen(
        [sys.executable, "-m", "ttt_mc", *args],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,  # its own process group, as a terminal or a batch job gives it
    )


def wait_for_rows(process: subprocess.Popen, run_dir: Path, rows: int, timeout: float = 300.0) -> None:
    """Block until the run has written ``rows`` metrics rows (the process must still be running then)."""
    deadline = time.monotonic() + timeout
    metrics = run_dir / "metrics.csv"
    while time.monotonic() < deadline:
        assert process.poll() is None, process.communicate()[1][-3000:]
        if metrics.is_file() and len(metrics.read_text().splitlines()) > rows:
            return
        time.sleep(0.01)
    process.kill()
    raise TimeoutError(f"{run_dir} did not reach {rows} rows")


def children(pid: int) -> list[int]:
    path = Path(f"/proc/{pid}/task/{pid}/children")
    return [int(p) for p in path.read_text().split()] if path.exists() else []


def still_running(pids: list[int], grace: float = 10.0) -> list[int]:
    """Those of ``pids`` alive after ``grace`` seconds (multiprocessing's resource tracker exits on its own)."""
    deadline = time.monotonic() + grace
    while (alive := [pid for pid in pids if Path(f"/proc/{pid}").exists()]) and time.monotonic() < deadline:
        time.sleep(0.1)
    return alive


@pytest.mark.parametrize("method", METHODS)
def test_same_seed_gives_the_same_curve(tmp_path, reference, method):
    train(tiny_cfg(method), tmp_path)
    assert curve(tmp_path) == reference[method]
    assert reference[method][2]["eval_success_rate"] != "" and int(reference[method][-1]["episodes"]) > 0


def test_another_seed_gives_another_curve(tmp_path, reference):
    train(tiny_cfg("oracle", "seed=1"), tmp_path)
    assert curve(tmp_path) != reference["oracle"]


@pytest.mark.slow
@pytest.mark.parametrize("method", METHODS)
def test_sigkill_then_resume_writes_the_curve_of_the_run_left_alone(tmp_path, reference, method):
    process = start_cli(method, tmp_path)
    wait_for_rows(process, tmp_path, 3)  # a checkpoint at 2; killed during iteration 4 or just after 3
    process.send_signal(signal.SIGKILL)
    assert process.wait(timeout=60) == -signal.SIGKILL
    assert RunDir(tmp_path).load_checkpoint()["iteration"] in (2, 4)
    train(tiny_cfg(method, f"resume={tmp_path}"), tmp_path)
    assert curve(tmp_path) == reference[method]


@pytest.mark.slow
@pytest.mark.parametrize(("method", "signum"), [("oracle", signal.SIGINT), ("ttt", signal.SIGTERM)])
def test_a_stop_signal_checkpoints_the_last_iteration_and_resume_continues(tmp_path, reference, method, signum):
    process = start_cli(method, tmp_path, "scale.num_workers=2")  # render workers for the pixel method
    wait_for_rows(process, tmp_path, 1)
    workers = children(process.pid)
    assert method == "oracle" or len(workers) >= 2, "the pixel run has its render workers"
    os.killpg(process.pid, signum)  # to the whole group, as Ctrl-C or a job scheduler sends it
    _, stderr = process.communicate(timeout=120)
    assert process.returncode == 128 + signum, stderr[-3000:]
    assert f"{signal.Signals(signum).name} received" in stderr
    stopped_at = RunDir(tmp_path).load_checkpoint()["iteration"]
    assert 1 <= stopped_at < ITERATIONS
    assert len(curve(tmp_path)) == stopped_at, "the checkpoint is the last finished iteration"
    assert not still_running(workers), "child processes (render workers) left running"
    train(tiny_cfg(method, f"resume={tmp_path}"), tmp_path)
    assert curve(tmp_path) == reference[method]


def test_a_checkpoint_write_that_fails_leaves_the_previous_one_and_resume_continues(
    tmp_path, reference, monkeypatch, torn_fdopen
):
    """The write of the second checkpoint (iteration 4) dies half way; the first stays loadable."""
    real_save = RunDir.save_checkpoint
    saves = []

    def dies_on_the_second(self, state):
        saves.append(state["iteration"])
        with monkeypatch.context() as patch:
            if len(saves) == 2:
                patch.setattr(os, "fdopen", torn_fdopen)
            real_save(self, state)

    monkeypatch.setattr(RunDir, "save_checkpoint", dies_on_the_second)
    with pytest.raises(OSError, match="disk full"):
        train(tiny_cfg("oracle"), tmp_path)
    monkeypatch.undo()
    assert saves == [2, 4]
    assert RunDir(tmp_path).load_checkpoint()["iteration"] == 2
    assert not list(tmp_path.glob(".*.tmp")), "no half-written file left behind"
    train(tiny_cfg("oracle", f"resume={tmp_path}"), tmp_path)
    assert curve(tmp_path) == reference["oracle"]


def test_a_checkpoint_without_the_run_state_is_refused_by_name(tmp_path):
    """A checkpoint of the older format (models and counters, no RNG or env state) cannot resume exactly."""
    train(tiny_cfg("oracle", "scale.iterations=2", "eval.every=0"), tmp_path)
    run = RunDir(tmp_path)
    old = {k: v for k, v in run.load_checkpoint().items() if k not in ("rng", "env", "carried_observation")}
    run.save_checkpoint(old)
    with pytest.raises(ValueError, match=r"lacks \['rng', 'env', 'carried_observation'\]"):
        train(tiny_cfg("oracle", "scale.iterations=3", "eval.every=0", f"resume={tmp_path}"), tmp_path)


class StopHere(Exception):
    """Raised right after a checkpoint is written: the run ends there, as a crash would."""


def test_a_ttt_variant_with_an_anchor_resumes_exactly(tmp_path, monkeypatch):
    """The anchored variant carries its pre-TTT reference encoder in the checkpoint: the run stopped after
    its first checkpoint and resumed writes the curve of the run left alone, TTT loss (anchor term included)
    too."""
    anchored = ["method.ttt.anchor=features", "method.ttt.anchor_weight=5.0", "method.ttt.trainable=last_blocks"]
    train(tiny_cfg("ttt", *anchored), tmp_path / "alone")
    real_save = RunDir.save_checkpoint

    def stops_after_the_first(self, state):
        real_save(self, state)
        raise StopHere

    with monkeypatch.context() as patch:
        patch.setattr(RunDir, "save_checkpoint", stops_after_the_first)
        with pytest.raises(StopHere):
            train(tiny_cfg("ttt", *anchored), tmp_path / "stopped")
    assert RunDir(tmp_path / "stopped").load_checkpoint()["iteration"] == 2
    train(tiny_cfg("ttt", *anchored, f"resume={tmp_path / 'stopped'}"), tmp_path / "stopped")
    alone = curve(tmp_path / "alone")
    assert curve(tmp_path / "stopped") == alone and alone[-1]["ttt_loss"] != ""
