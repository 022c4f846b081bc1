"""The Hydra command line, run as a user would: ``python -m ttt_mc ...`` in a subprocess."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

TINY = [
    "scale.num_envs=2",
    "scale.horizon=8",
    "scale.image_size=32",
    "scale.num_workers=1",
    "scale.iterations=2",
    "ppo.epochs=1",
    "ppo.minibatches=2",
]


def run_cli(*args: str, cwd) -> subprocess.CompletedProcess:
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    return subprocess.run(
        [sys.executable, "-m", "ttt_mc", *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=600
    )


def test_cli_trains_ttt_and_resumes(tmp_path):
    run_dir = tmp_path / "run"
    first = run_cli(
        "task=franka_reach", "method=ttt", "method.ttt.every_k=1", *TINY, f"hydra.run.dir={run_dir}", cwd=tmp_path
    )
    assert first.returncode == 0, first.stderr[-3000:]
    assert {"config.yaml", "metrics.csv", "checkpoint.pt", "curves.png"} <= {p.name for p in run_dir.iterdir()}
    assert "success_rate=" in first.stdout
    second = run_cli(f"resume={run_dir}", "scale.iterations=3", cwd=tmp_path)
    assert second.returncode == 0, second.stderr[-3000:]
    assert len((run_dir / "metrics.csv").read_text().splitlines()) == 1 + 3


@pytest.mark.parametrize(
    ("override", "valid"),
    [("task=franka_fly", "franka_reach"), ("method=ttx", "mvp"), ("encoder=vit_huge", "vit_tiny")],
)
def test_unknown_names_list_the_valid_ones(tmp_path, override, valid):
    result = run_cli(override, *TINY, cwd=tmp_path)
    assert result.returncode != 0
    assert valid in result.stderr


def test_default_run_folder_and_resume_cannot_switch_task(tmp_path):
    assert run_cli("method=oracle", *TINY, cwd=tmp_path).returncode == 0
    (run_dir,) = (tmp_path / "runs").iterdir()
    assert run_dir.name.startswith("franka_reach_oracle_") and (run_dir / "checkpoint.pt").is_file()
    result = run_cli(f"resume={run_dir}", "task=franka_pick", cwd=tmp_path)
    assert result.returncode != 0 and "cannot resume" in result.stderr
