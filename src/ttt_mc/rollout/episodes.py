"""Run a policy on a batched TorchRL env for a fixed number of episodes and summarise them honestly.

Counting rule: each env of the batch is given a quota of episodes (``num_episodes`` split as evenly as possible)
and only its first ``quota`` episodes count. Taking "the first ``num_episodes`` to finish" instead would favour
short episodes (e.g. ones cut short by an arm contact) and bias the success rate.

``policy(td)`` writes ``td["action"]`` (a TensorDict module such as the training's rollout policy, or any
callable). A stateful policy (e.g. :class:`ScriptedPolicy`) and the ``adapter`` may define
``episode_start(env_ids)``; the ``adapter`` also gets ``observe(td)`` with each observation of the running episodes
before the policy acts on it (deployment-time TTT reads the frames there).
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np
import torch
from tensordict import TensorDictBase
from torchrl.envs import EnvBase
from torchrl.envs.utils import ExplorationType, set_exploration_type, step_mdp

from ttt_mc._io import atomic_write_bytes
from ttt_mc.envs.scripted import ScriptedController

Z_95 = 1.959963984540054  # two-sided 95 % normal quantile


def wilson_interval(successes: int, n: int, z: float = Z_95) -> tuple[float, float]:
    """Wilson score interval (95 % by default) of a success rate ``successes / n``.

    Unlike the normal approximation it stays inside [0, 1] and is not empty at 0 or n successes.
    """
    if not isinstance(n, (int, np.integer)) or n <= 0:
        raise ValueError(f"n must be a positive number of episodes, got {n!r}")
    if not 0 <= successes <= n:
        raise ValueError(f"successes must be in [0, n={n}], got {successes!r}")
    p = successes / n
    denominator = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denominator
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denominator
    low = 0.0 if successes == 0 else max(0.0, centre - half)  # exact at the ends (no rounding residue)
    high = 1.0 if successes == n else min(1.0, centre + half)
    return low, high


class EpisodeAdapter(Protocol):
    """What :func:`run_episodes` calls on its ``adapter`` (e.g. deployment-time TTT)."""

    def episode_start(self, env_ids: np.ndarray) -> None: ...

    def observe(self, td: TensorDictBase) -> None: ...


@dataclass(frozen=True)
class EpisodeResults:
    """Per-episode outcomes, in the order the episodes finished; ``env_index`` says which env ran each."""

    success: np.ndarray  # bool (E,)
    returns: np.ndarray  # float (E,)
    lengths: np.ndarray  # int (E,)
    env_index: np.ndarray  # int (E,)

    @property
    def num_episodes(self) -> int:
        return int(self.success.size)

    @property
    def success_rate(self) -> float:
        return float(self.success.mean())

    @property
    def success_interval(self) -> tuple[float, float]:
        return wilson_interval(int(self.success.sum()), self.num_episodes)

    @property
    def mean_return(self) -> float:
        return float(self.returns.mean())

    def summary(self) -> dict[str, float]:
        low, high = self.success_interval
        return {
            "episodes": self.num_episodes,
            "success_rate": self.success_rate,
            "success_low": low,
            "success_high": high,
            "mean_return": self.mean_return,
            "mean_length": float(self.lengths.mean()),
        }

    def write_csv(self, path: str | Path) -> Path:
        """One row per episode: episode, env, success (0/1), return, length (written atomically)."""
        text = io.StringIO()
        writer = csv.writer(text, lineterminator="\n")
        writer.writerow(["episode", "env", "success", "return", "length"])
        rows = zip(self.env_index, self.success, self.returns, self.lengths, strict=True)
        for i, (env, ok, ret, length) in enumerate(rows):
            writer.writerow([i, int(env), int(ok), f"{ret:.6g}", int(length)])
        return atomic_write_bytes(path, text.getvalue().encode())


def episode_quotas(num_episodes: int, num_envs: int) -> np.ndarray:
    """``num_episodes`` split over ``num_envs`` envs, the first ones taking the remainder."""
    quotas = np.full(num_envs, num_episodes // num_envs, dtype=np.int64)
    quotas[: num_episodes % num_envs] += 1
    return quotas


def _column(td: TensorDictBase, key: str, num_envs: int) -> np.ndarray:
    return td[key].reshape(num_envs).detach().cpu().numpy()


def run_episodes(
    env: EnvBase,
    policy: Callable[[TensorDictBase], TensorDictBase],
    num_episodes: int,
    *,
    deterministic: bool = True,
    adapter: EpisodeAdapter | None = None,
    synchronous: bool = False,
    on_step: Callable[[TensorDictBase], None] | None = None,
) -> EpisodeResults:
    """Step the batched ``env`` (batch size [N]) under ``policy`` until ``num_episodes`` episodes have counted.

    ``deterministic``: the policy's mean action (TorchRL's ``ExplorationType.DETERMINISTIC``), else a sample.
    ``synchronous``: every env starts its episodes together, in rounds of N; a round ends when all its
    episodes have ended (envs that finished early keep stepping uncounted). Adapters that restore weights per
    episode need this when N > 1: ``episode_start`` then names all envs at once. Otherwise finished envs reset
    on their own (``step_and_maybe_reset``).
    ``on_step(td)``: called with each step's tensordict (action and ``next``), e.g. to record frames.
    """
    if not isinstance(num_episodes, int) or num_episodes <= 0:
        raise ValueError(f"num_episodes must be a positive int, got {num_episodes!r}")
    if len(env.batch_size) != 1:
        raise ValueError(f"run_episodes needs an env with a 1-D batch size [N], got {tuple(env.batch_size)}")
    num_envs = env.batch_size[0]
    quotas = episode_quotas(num_episodes, num_envs)
    counted = np.zeros(num_envs, dtype=np.int64)
    running_return = np.zeros(num_envs)
    running_length = np.zeros(num_envs, dtype=np.int64)
    finished_round = np.zeros(num_envs, dtype=bool)
    outcomes: list[tuple[bool, float, int, int]] = []
    starters = _episode_starters(policy, adapter)
    exploration = ExplorationType.DETERMINISTIC if deterministic else ExplorationType.RANDOM

    def start(ids: np.ndarray) -> None:
        running_return[ids], running_length[ids] = 0.0, 0
        for episode_start in starters:
            episode_start(ids)

    td = env.reset()
    start(np.arange(num_envs))
    with set_exploration_type(exploration):
        while (counted < quotas).any():
            if adapter is not None:  # the rows of running episodes (a synchronous round's finished envs idle)
                adapter.observe(td[torch.as_tensor(~finished_round)] if finished_round.any() else td)
            with torch.no_grad():
                td = policy(td)
            td, next_td = env.step_and_maybe_reset(td) if not synchronous else (env.step(td), None)
            if on_step is not None:
                on_step(td)
            reward = _column(td, ("next", "reward"), num_envs)
            done = _column(td, ("next", "done"), num_envs).astype(bool) & ~finished_round
            success = _column(td, ("next", "success"), num_envs).astype(bool)
            running_return += np.where(finished_round, 0.0, reward)
            running_length += ~finished_round
            for i in np.flatnonzero(done & (counted < quotas)):
                outcomes.append((bool(success[i]), float(running_return[i]), int(running_length[i]), int(i)))
                counted[i] += 1
            if synchronous:
                finished_round |= done
                if finished_round.all() and (counted < quotas).any():
                    td, finished_round[:] = env.reset(), False
                    start(np.arange(num_envs))
                else:
                    td = step_mdp(td)
            else:
                td = next_td
                if done.any():
                    start(np.flatnonzero(done))
    success, returns, lengths, env_index = (np.array(column) for column in zip(*outcomes, strict=True))
    return EpisodeResults(success.astype(bool), returns.astype(float), lengths.astype(np.int64), env_index)


def _episode_starters(policy: object, adapter: object) -> Sequence[Callable[[np.ndarray], None]]:
    return [obj.episode_start for obj in (policy, adapter) if hasattr(obj, "episode_start")]


class ScriptedPolicy:
    """The oracle-state scripted controller of a PixMC env (or a ``TransformedEnv`` of one), for run_episodes."""

    def __init__(self, env: EnvBase) -> None:
        self.controller = ScriptedController(getattr(env, "base_env", env))

    def episode_start(self, env_ids: np.ndarray) -> None:
        self.controller.reset(env_ids.tolist())

    def __call__(self, td: TensorDictBase) -> TensorDictBase:
        return self.controller(td)
