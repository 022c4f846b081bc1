"""``TrainState``: everything a run needs to continue exactly where it stopped, saved and restored in one place.

A checkpoint is taken at an iteration boundary. It holds the learnable modules and optimizers (and the TTT hook),
the counters, the episode windows the success rate is computed over, the metrics rows, every random generator
(Python, NumPy, torch, and the environments' own generator inside the env state), the environments' physics and
bookkeeping, and the observation the collector carries into the next iteration (with the ``RewardSum``
accumulator ``episode_reward``). Restoring all of it makes a resumed run write the curve of the run left alone.

Top-level keys stay flat (``actor``, ``critic``, ``mae``, ``iteration`` ...) so that readers such as evaluation
can load the models from a checkpoint without this class.
"""

from __future__ import annotations

import random
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
import torch
from tensordict import TensorDictBase
from torchrl.collectors import Collector


class Stateful(Protocol):
    def state_dict(self) -> dict: ...

    def load_state_dict(self, state_dict: dict) -> None: ...


class ResumableEnv(Protocol):
    def get_state(self) -> dict: ...

    def set_state(self, state: dict) -> None: ...


def rng_state() -> dict:
    """The process-wide generators: Python's, NumPy's legacy global one, torch's CPU (and CUDA) generators."""
    state = {"python": random.getstate(), "numpy": np.random.get_state(), "torch": torch.get_rng_state()}
    if torch.cuda.is_available():
        state["cuda"] = torch.cuda.get_rng_state_all()
    return state


def set_rng_state(state: Mapping) -> None:
    random.setstate(state["python"])
    np.random.set_state(state["numpy"])
    torch.set_rng_state(state["torch"])
    if "cuda" in state and torch.cuda.is_available():
        torch.cuda.set_rng_state_all(state["cuda"])


def carried_observation(collector: Collector) -> TensorDictBase:
    """The observation the collector steps from next (TorchRL keeps it in ``_carrier``; there is no public API)."""
    return collector._carrier.clone()


def set_carried_observation(collector: Collector, observation: TensorDictBase) -> None:
    collector._carrier = observation.clone()


@dataclass
class EpisodeWindows:
    """Success flags and returns of the last ``size`` finished episodes (PixMC reports the last 200)."""

    size: int
    successes: deque[float] = field(init=False)
    returns: deque[float] = field(init=False)

    def __post_init__(self) -> None:
        self.successes, self.returns = deque(maxlen=self.size), deque(maxlen=self.size)

    def record(self, batch: TensorDictBase) -> None:
        """Add the episodes that ended in ``batch`` (a collected [N, T] batch with ``episode_reward``)."""
        done = batch["next", "done"].squeeze(-1)
        self.successes.extend(batch["next", "success"][done].float().flatten().tolist())
        self.returns.extend(batch["next", "episode_reward"][done].flatten().tolist())

    @property
    def success_rate(self) -> float:
        return float(np.mean(self.successes)) if self.successes else 0.0

    @property
    def mean_return(self) -> float:
        return float(np.mean(self.returns)) if self.returns else float("nan")


RUN_KEYS = ("iteration", "frames", "elapsed", "successes", "returns", "rows", "rng", "env", "carried_observation")


class TrainState:
    """The mutable state of one training run; ``state_dict()`` / ``load_state_dict()`` cover all of it.

    ``modules``: named objects with ``state_dict``/``load_state_dict`` (actor, critic, optimizer, mae, ttt, ...);
    ``None`` entries are saved as ``None`` (e.g. no encoder for the oracle). ``env`` is the base env
    (``get_state``/``set_state``), ``collector`` the collector stepping it. The ``logger``'s state is saved
    under ``"logger"``; it is restored where the logger is made (``torchrl.record.loggers.get_logger``).
    """

    def __init__(
        self,
        modules: Mapping[str, Stateful | None],
        env: ResumableEnv,
        collector: Collector,
        success_window: int,
        logger: Stateful | None = None,
    ) -> None:
        self.modules = dict(modules)
        self.env = env
        self.collector = collector
        self.logger = logger
        self.iteration = 0
        self.frames = 0
        self.elapsed = 0.0
        self.episodes = EpisodeWindows(success_window)
        self.rows: list[dict] = []

    def state_dict(self) -> dict[str, Any]:
        return {
            **{name: None if module is None else module.state_dict() for name, module in self.modules.items()},
            "iteration": self.iteration,
            "frames": self.frames,
            "elapsed": self.elapsed,
            "successes": list(self.episodes.successes),
            "returns": list(self.episodes.returns),
            "rows": [dict(row) for row in self.rows],
            "rng": rng_state(),
            "env": self.env.get_state(),
            "carried_observation": carried_observation(self.collector),
            "logger": None if self.logger is None else self.logger.state_dict(),
        }

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        """Restore a checkpoint; call it after the collector is built (building one draws random numbers)."""
        missing = [key for key in (*self.modules, *RUN_KEYS) if key not in state]
        if missing:
            raise ValueError(
                f"the checkpoint lacks {missing}: it was not written by this version of ttt_mc's training loop"
            )
        for name, module in self.modules.items():
            if module is not None:
                module.load_state_dict(state[name])
        self.iteration, self.frames, self.elapsed = state["iteration"], state["frames"], state["elapsed"]
        self.episodes = EpisodeWindows(self.episodes.size)
        self.episodes.successes.extend(state["successes"])
        self.episodes.returns.extend(state["returns"])
        self.rows = [dict(row) for row in state["rows"]]
        self.env.set_state(state["env"])
        set_carried_observation(self.collector, state["carried_observation"])
        set_rng_state(state["rng"])
