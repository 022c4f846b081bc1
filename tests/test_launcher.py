"""A grid's run in a worker process stops, with a checkpoint, when its launcher is gone (ttt_mc._launcher)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

from ttt_mc._launcher import LAUNCHER_PID, launcher_gone, launcher_of_this_process, mark_launcher
from ttt_mc.training.interrupt import StopOnSignal, TrainingInterrupted

WORKER = textwrap.dedent(
    """
    import sys, time
    from ttt_mc.training.interrupt import StopOnSignal
    with StopOnSignal() as stop:
        print("ready", flush=True)
        for _ in range(1200):  # the training loop's check, once an iteration
            if stop.check():
                print(int(stop.received), stop.reason, flush=True)
                break
            time.sleep(0.05)
    """
)
LAUNCHER = textwrap.dedent(
    """
    import subprocess, sys, time
    from ttt_mc._launcher import mark_launcher
    mark_launcher()
    subprocess.Popen([sys.executable, "-c", sys.argv[1]], stdout=open(sys.argv[2], "w"))
    time.sleep(120)
    """
)


def wait_for(path: Path, lines: int, timeout: float = 60.0) -> list[str]:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        found = path.read_text().splitlines() if path.exists() else []
        if len(found) >= lines:
            return found
        time.sleep(0.1)
    raise AssertionError(f"{path} has {found} after {timeout} s")


def test_a_worker_stops_when_its_launcher_is_killed(tmp_path):
    out = tmp_path / "worker.txt"
    launcher = subprocess.Popen([sys.executable, "-c", LAUNCHER, WORKER, str(out)])
    try:
        assert wait_for(out, 1) == ["ready"]
        launcher.send_signal(signal.SIGKILL)  # no handler, no forwarding: only the worker's own check can tell
        launcher.wait(timeout=30)
        assert wait_for(out, 2)[1] == f"{int(signal.SIGHUP)} the grid's launcher (pid {launcher.pid}) exited"
    finally:
        launcher.kill()


def test_the_launcher_itself_and_a_single_run_never_count_as_orphaned(monkeypatch):
    monkeypatch.delenv(LAUNCHER_PID, raising=False)
    assert launcher_of_this_process() is None and StopOnSignal().check() is None  # a single run
    mark_launcher()
    assert os.environ[LAUNCHER_PID] == str(os.getpid())
    assert launcher_of_this_process() is None and StopOnSignal().check() is None  # the launcher, in-process jobs
    monkeypatch.setenv(LAUNCHER_PID, str(os.getppid()))
    assert launcher_of_this_process() == os.getppid() and not launcher_gone(os.getppid())
    assert launcher_gone(os.getppid() + 1) and not launcher_gone(None)


def test_the_interruption_says_why_it_stopped():
    by_signal = TrainingInterrupted(signal.SIGTERM, 3, "run/checkpoint.pt")
    assert str(by_signal).startswith("SIGTERM received: stopped after iteration 3; checkpoint run/checkpoint.pt")
    orphaned = TrainingInterrupted(signal.SIGHUP, 3, "c.pt", "the grid's launcher (pid 7) exited")
    assert str(orphaned).startswith("the grid's launcher (pid 7) exited: stopped after iteration 3")
    assert orphaned.exit_code == 128 + signal.SIGHUP
    in_a_grid = TrainingInterrupted(signal.SIGINT, 3, "runs/g/method=mvp,seed=0/checkpoint.pt")
    assert str(in_a_grid).endswith("(continue with python -m ttt_mc \"resume='runs/g/method=mvp,seed=0'\")")
    assert str(by_signal).endswith("(continue with python -m ttt_mc resume=run)")
