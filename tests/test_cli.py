"""The Hydra command line, run as a user would: ``python -m ttt_mc ...`` in a subprocess."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from ttt_mc.__main__ import main
from ttt_mc._launcher import LAUNCHER_PID

TINY = [
    "scale.num_envs=2",
    "scale.horizon=8",
    "scale.image_size=32",
    "scale.num_workers=1",
    "scale.threads=1",  # the suite's two workers share two cores: one thread each
    "scale.physics_threads=1",
    "perf=exact",  # the compiled encoder's start-up is not what these tests check (test_fast_path.py)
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
    assert f"run folder: {run_dir}" in first.stdout and "reached: " in first.stdout
    second = run_cli(f"resume={run_dir}", "scale.iterations=3", cwd=tmp_path)
    assert second.returncode == 0, second.stderr[-3000:]
    assert len((run_dir / "metrics.csv").read_text().splitlines()) == 1 + 3


def assert_user_error(status: int | str | None, stderr: str, *expected: str) -> None:
    """Exit status 2, one ``error:`` line on stderr naming what was expected, no traceback."""
    assert status == 2, stderr[-3000:]
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), stderr[-3000:]
    assert "Traceback" not in stderr and "expected" in lines[0]
    for text in expected:
        assert text in lines[0], lines[0]


def refused(result: subprocess.CompletedProcess, *expected: str) -> None:
    """:func:`assert_user_error` of a finished ``python -m ttt_mc``."""
    assert_user_error(result.returncode, result.stderr, *expected)


def refused_in_process(monkeypatch, capsys, cwd, arguments: list[str], *expected: str) -> None:
    """:func:`assert_user_error` of the CLI's entry point run in this process, ``arguments`` in ``sys.argv`` (a
    process start fewer; ``python -m ttt_mc`` itself: :func:`refused`)."""
    monkeypatch.chdir(cwd)
    monkeypatch.setattr(sys, "argv", ["ttt_mc", *arguments])
    monkeypatch.delenv(LAUNCHER_PID, raising=False)  # main() marks its process as a launcher
    with pytest.raises(SystemExit) as stopped:
        main()
    assert_user_error(stopped.value.code, capsys.readouterr().err, *expected)


@pytest.mark.parametrize(
    ("override", "expected"),
    [
        ("task=franka_fly", "franka_reach"),
        ("method=ttx", "mvp"),
        ("encoder=vit_huge", "vit_tiny"),
        ("scale.num_envs=abc", "scale.num_envs='abc': expected a positive integer"),
        ("scale.num_envs=100000000", "cpu memory"),
    ],
)
def test_bad_input_is_one_line_and_leaves_no_run_folder(tmp_path, monkeypatch, capsys, override, expected):
    refused_in_process(monkeypatch, capsys, tmp_path, [*TINY, override], expected)
    assert not (tmp_path / "runs").exists(), "refused before Hydra creates the run folder"


def test_the_command_refuses_bad_input_in_one_line_before_it_writes(tmp_path):
    refused(run_cli(*TINY, "task=franka_fly", cwd=tmp_path), "franka_reach")
    assert not (tmp_path / "runs").exists()


def test_default_run_folder_and_resume_cannot_switch_task(tmp_path, monkeypatch, capsys):
    assert run_cli("method=oracle", *TINY, cwd=tmp_path).returncode == 0
    (run_dir,) = (tmp_path / "runs").iterdir()
    assert run_dir.name.startswith("franka_reach_oracle_") and (run_dir / "checkpoint.pt").is_file()
    before = {p.name: p.stat().st_mtime_ns for p in run_dir.rglob("*")}
    switched = [f"resume={run_dir}", "task=franka_pick"]
    refused_in_process(monkeypatch, capsys, tmp_path, switched, "task=franka_pick: expected")
    (run_dir / "checkpoint.pt").unlink()
    refused_in_process(monkeypatch, capsys, tmp_path, [f"resume={run_dir}"], "expected a checkpoint.pt in it")
    del before["checkpoint.pt"]
    assert {p.name: p.stat().st_mtime_ns for p in run_dir.rglob("*")} == before, "the run folder is untouched"
