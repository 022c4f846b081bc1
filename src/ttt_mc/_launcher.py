"""Which process launched this one, so that a grid's runs in worker processes stop when their launcher is gone.

With more than one run at a time the local launcher (hydra-joblib) trains each in a worker process. A signal to
the launcher alone (``kill <pid>``) would leave those workers training with no one to report to; so the training
command's main process records its pid in the environment (:func:`mark_launcher`) before Hydra starts anything,
and a run whose parent is that process checks, each iteration, that it still is (:func:`launcher_gone`): when
not, the run checkpoints and stops as on SIGTERM. Light on purpose: the CLI imports it before torch.
"""

from __future__ import annotations

import os

LAUNCHER_PID = "TTT_MC_LAUNCHER_PID"


def mark_launcher() -> None:
    """Record this process as the launcher of the processes it starts."""
    os.environ[LAUNCHER_PID] = str(os.getpid())


def launcher_of_this_process() -> int | None:
    """The launcher's pid where this process is a worker it started (joblib's); None in the launcher itself, in
    a single run, and where the launcher is not the parent (a SLURM job, a render worker)."""
    value = os.environ.get(LAUNCHER_PID)
    return int(value) if value is not None and value == str(os.getppid()) else None


def launcher_gone(launcher: int | None) -> bool:
    """Whether the launcher this worker had (:func:`launcher_of_this_process` at its start) has exited."""
    return launcher is not None and os.getppid() != launcher
