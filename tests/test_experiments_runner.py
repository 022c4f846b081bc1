"""The sweep runner: deterministic run folders, parallel-run count, and skip/resume of a grid's runs."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest
import torch

from ttt_mc._cli import compose_config
from ttt_mc.assembly.run_dir import RunDir
from ttt_mc.experiments import runner
from ttt_mc.experiments.collect import collect, read_csv
from ttt_mc.experiments.report import write_report

GRID = [
    "method=oracle",
    "scale.num_envs=2",
    "scale.horizon=4",
    "scale.num_workers=1",
    "scale.threads=1",  # the suite's two workers share two cores: one thread each
    "scale.physics_threads=1",
    "perf=exact",  # the compiled encoder's start-up is not what these tests check (test_fast_path.py)
    "ppo.epochs=1",
    "ppo.minibatches=2",
    "progress=false",
]


def test_run_folder_name_is_the_overrides_made_safe():
    assert runner.run_folder_name("method=mvp,seed=0") == "method=mvp,seed=0"
    assert runner.run_folder_name("encoder.checkpoint=/data/mae.pth") == "encoder.checkpoint=_data_mae.pth"
    assert runner.run_folder_name("") == "defaults"
    long_a, long_b = "x=" + "a" * 300, "x=" + "a" * 299 + "b"
    assert len(runner.run_folder_name(long_a)) == runner.MAX_NAME_LENGTH
    assert runner.run_folder_name(long_a) != runner.run_folder_name(long_b)


def test_parallel_runs_divides_the_cores_by_what_one_run_uses(monkeypatch):
    monkeypatch.setattr(runner, "available_cpus", lambda: 16)
    assert runner.cores_per_run(1, 1) == 1  # one render worker renders in the main process
    assert runner.cores_per_run(1, 2) == 3
    assert runner.parallel_runs(1, 1) == 16
    assert runner.parallel_runs(1, 2) == 5
    assert runner.parallel_runs(None, 2) == 1  # torch's default takes every core
    assert runner.parallel_runs(2, "auto") == 1
    monkeypatch.setattr(runner, "available_cpus", lambda: 2)
    assert runner.parallel_runs(1, 2) == 1  # never zero


def fake_run(tmp_path, iterations: int, reached: int | None):
    cfg = compose_config("config", [f"scale.iterations={iterations}"])
    run = RunDir(tmp_path / "run")
    run.save_config(cfg)
    if reached is not None:
        run.save_checkpoint({"iteration": reached})
    return cfg, run.root


def test_skip_or_resume_follows_the_checkpoint(tmp_path):
    cfg, root = fake_run(tmp_path, iterations=4, reached=None)
    assert runner.skip_or_resume(cfg, root) is cfg  # no checkpoint: train from the start
    cfg, root = fake_run(tmp_path, iterations=4, reached=2)
    assert runner.skip_or_resume(cfg, root).resume == str(root)
    cfg, root = fake_run(tmp_path, iterations=4, reached=4)
    assert runner.skip_or_resume(cfg, root) is None
    cfg.progress = False  # speed-only settings may differ
    assert runner.skip_or_resume(cfg, root) is None
    cfg.scale.iterations = 6  # a longer grid extends its finished runs
    assert runner.skip_or_resume(cfg, root).resume == str(root)


def test_a_folder_trained_with_other_settings_is_refused(tmp_path):
    cfg, root = fake_run(tmp_path, iterations=4, reached=2)
    cfg.seed = 1
    with pytest.raises(ValueError, match=r"seed: 0 -> 1"):
        runner.skip_or_resume(cfg, root)


def run_grid(*args: str, cwd, **popen) -> subprocess.Popen:
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    command = [sys.executable, "-m", "ttt_mc", "-m", *GRID, *args]
    return subprocess.Popen(
        command, cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, **popen
    )


def finish(process: subprocess.Popen) -> str:
    output, _ = process.communicate(timeout=600)
    assert process.returncode == 0, output[-3000:]
    return output


def metrics(run_dir) -> list[dict]:
    return read_csv(run_dir / "metrics.csv")


@pytest.mark.slow
def test_grid_runs_in_parallel_then_skips_when_run_again(tmp_path):
    grid = ("seed=0,1", "scale.iterations=2", "hydra.launcher.n_jobs=2")
    finish(run_grid(*grid, cwd=tmp_path))
    sweep = tmp_path / "runs" / "multirun"
    runs = sorted(path for path in sweep.iterdir() if path.is_dir())
    assert [run.name.rsplit(",", 1)[-1] for run in runs] == ["seed=0", "seed=1"]
    assert not any(key in run.name for run in runs for key in ("progress", "num_workers", "n_jobs"))  # speed only
    assert all(len(metrics(run)) == 2 for run in runs)
    stamps = [run.joinpath("checkpoint.pt").stat().st_mtime_ns for run in runs]

    again = finish(run_grid(*grid, cwd=tmp_path))
    assert again.count("skipped: complete (2/2 iterations)") == 2
    assert [run.joinpath("checkpoint.pt").stat().st_mtime_ns for run in runs] == stamps

    # what the grid wrote is what collect and the report read
    assert len(read_csv(collect(sweep))) == 2 * 2
    report = write_report(sweep, tmp_path / "docs" / "results.md", reps=200).read_text()
    assert "| franka_reach | oracle | 2 | 16 |" in report


@pytest.mark.slow
def test_a_grid_cut_off_after_its_first_checkpoint_resumes(tmp_path):
    iterations = 12  # the cut comes at the first checkpoint, an iteration or two in
    grid = ("seed=0", f"scale.iterations={iterations}", "scale.checkpoint_every=1", "hydra.launcher.n_jobs=1")
    process = run_grid(*grid, cwd=tmp_path, start_new_session=True)
    deadline = time.monotonic() + 300
    checkpoints = []
    while not checkpoints and time.monotonic() < deadline and process.poll() is None:
        checkpoints = list((tmp_path / "runs" / "multirun").glob("*/checkpoint.pt"))
        time.sleep(0.02)
    os.killpg(process.pid, signal.SIGKILL)  # the run and everything it started, mid-training
    process.communicate()
    assert checkpoints, "no checkpoint appeared before the cut"
    run_dir = checkpoints[0].parent
    reached = torch.load(checkpoints[0], weights_only=False)["iteration"]
    assert 1 <= reached < iterations
    kept = metrics(run_dir)[:reached]

    output = finish(run_grid(*grid, cwd=tmp_path))
    assert f"from iteration {reached}/{iterations}" in output
    rows = metrics(run_dir)
    assert [int(row["iteration"]) for row in rows] == list(range(1, iterations + 1))
    assert rows[:reached] == kept  # the rows before the cut come from the checkpoint, not a new run
