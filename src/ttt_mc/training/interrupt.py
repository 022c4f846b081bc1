"""SIGINT / SIGTERM end a run at the next iteration boundary, with a checkpoint, instead of mid-update.

The first signal is remembered and the loop stops after the iteration in progress (saving a checkpoint of it);
a second one interrupts at once, as Python's default SIGINT handling would (workers are still stopped by the
loop's ``finally``). A grid's run in a worker process stops the same way when its launcher has exited
(:mod:`ttt_mc._launcher`).
"""

from __future__ import annotations

import signal
import threading
from pathlib import Path
from types import FrameType

from ttt_mc._cli import override
from ttt_mc._launcher import launcher_gone, launcher_of_this_process

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class TrainingInterrupted(RuntimeError):
    """A run stopped by a signal; its last finished iteration is checkpointed. ``exit_code`` = 128 + signal."""

    def __init__(self, signum: int, iteration: int, checkpoint: str, reason: str | None = None) -> None:
        super().__init__(
            f"{reason or signal.Signals(signum).name + ' received'}: stopped after iteration {iteration}; "
            f"checkpoint {checkpoint} (continue with python -m ttt_mc {override('resume', Path(checkpoint).parent)})"
        )
        self.signum = signum
        self.exit_code = 128 + signum


class StopOnSignal:
    """Context manager: while active, SIGINT/SIGTERM set ``received`` (the signal number) instead of raising;
    :meth:`check` also stops a grid's worker whose launcher has exited (``received`` SIGHUP, with ``reason``)."""

    def __init__(self) -> None:
        self.received: int | None = None
        self.reason: str | None = None
        self._previous: dict[int, object] = {}
        self._launcher = launcher_of_this_process()

    def check(self) -> int | None:
        """The stop signal received so far, SIGHUP if the launcher is gone, or None: go on."""
        if self.received is None and launcher_gone(self._launcher):
            self.received, self.reason = signal.SIGHUP, f"the grid's launcher (pid {self._launcher}) exited"
        return self.received

    def _handle(self, signum: int, frame: FrameType | None) -> None:
        if self.received is not None:  # a second signal: stop now
            raise KeyboardInterrupt(signal.Signals(signum).name)
        self.received = signum

    def __enter__(self) -> StopOnSignal:
        if threading.current_thread() is threading.main_thread():  # handlers can only be set there
            for signum in STOP_SIGNALS:
                self._previous[signum] = signal.signal(signum, self._handle)
        return self

    def __exit__(self, *exc_info: object) -> None:
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)
        self._previous.clear()
