"""The PixMC tasks for Gymnasium users: importing this module registers every task in gymnasium's registry.

    import gymnasium as gym
    import ttt_mc.envs.gym  # noqa: F401  (registers ttt_mc/FrankaReach-v0, ..., ttt_mc/KukaMove-v0)

    env = gym.make("ttt_mc/FrankaPick-v0", image_size=64, distractor="color")
    envs = gym.make_vec("ttt_mc/FrankaPick-v0", num_envs=256, pixels=False)  # one batched simulator

``import ttt_mc`` registers nothing; this module does, on import. Ids are the task names in CamelCase
(``franka_reach`` -> ``ttt_mc/FrankaReach-v0``); keyword arguments are those of :func:`ttt_mc.envs.make_env`
(``image_size``, ``pixels``, ``num_workers``, ``reward_scales``, ``episode_length``, the task's variants such as
``object`` and ``distractor``), and ``seed`` goes to ``reset(seed=...)`` as usual.

Observations keep the TorchRL env's layout: a ``Dict`` with ``pixels`` uint8 (3, H, W) (channels first, as
the encoders take them; only when ``pixels=True``), ``proprio`` and ``state`` float32 vectors in [-5, 5]. The
rest of the step output is in ``info``: ``success`` (the episode's success flag so far), ``unstable`` (see
``PixMCEnv``) and ``reward_terms`` (each scaled reward term; they sum to the reward).

``gymnasium.make_vec`` (vectorization mode ``"vector_entry_point"``, the default for these ids) gives a
:class:`PixMCVectorEnv`: ONE batched ``PixMCEnv`` over ``mujoco.batch``, not N copies. It auto-resets in
gymnasium's ``SAME_STEP`` mode: a step that ends an episode returns the new episode's first observation, with
the last one in ``info["final_obs"]`` (an object array, masked by ``info["_final_obs"]``); that step's
``info["success"]`` is the finished episode's flag. ``vectorization_mode="sync"`` / ``"async"`` also work, over
single envs.
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
import torch
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from tensordict import TensorDict, TensorDictBase

from ttt_mc.envs import constants as C
from ttt_mc.envs.factory import make_env, option_names
from ttt_mc.envs.pixmc_env import PixMCEnv
from ttt_mc.envs.tasks import TASKS

NAMESPACE = "ttt_mc"
VERSION = 0
OBSERVATION_KEYS = ("pixels", "proprio", "state")


def gym_id(task: str) -> str:
    """``franka_reach`` -> ``ttt_mc/FrankaReach-v0``."""
    return f"{NAMESPACE}/{''.join(part.capitalize() for part in task.split('_'))}-v{VERSION}"


def _single_observation_space(env: PixMCEnv) -> spaces.Dict:
    vectors = {
        key: spaces.Box(-C.OBS_CLIP, C.OBS_CLIP, (env.observation_spec[key].shape[-1],), np.float32)
        for key in ("proprio", "state")
    }
    if env.from_pixels:
        vectors["pixels"] = spaces.Box(0, 255, (3, env.image_size, env.image_size), np.uint8)
    return spaces.Dict({key: vectors[key] for key in OBSERVATION_KEYS if key in vectors})


def _single_action_space(env: PixMCEnv) -> spaces.Box:
    return spaces.Box(-C.ACTION_CLIP, C.ACTION_CLIP, (env.robot.num_dofs,), np.float32)


def _observation(td: TensorDictBase) -> dict[str, np.ndarray]:
    """The batched observation arrays of a PixMCEnv output, (N, ...) each."""
    present = td.keys()  # (a TensorDict has no `in`)
    return {key: td[key].numpy() for key in OBSERVATION_KEYS if key in present}


def _info(td: TensorDictBase) -> dict[str, Any]:
    """success, unstable (N,) bool and reward_terms {name: (N,) float32} of a PixMCEnv output."""
    return {
        "success": td["success"].reshape(-1).numpy(),
        "unstable": td["unstable"].reshape(-1).numpy(),
        "reward_terms": {name: term.reshape(-1).numpy() for name, term in td["reward_terms"].items()},
    }


class _PixMCAdapter:
    """What both Gymnasium classes do with their PixMCEnv: building it, seeding, stepping numpy actions, closing."""

    _env: PixMCEnv

    def _make(self, task: str, num_envs: int, image_size: int, pixels: bool, options: dict[str, Any]) -> PixMCEnv:
        """make_env, but an unknown keyword is a TypeError as for any constructor (wrappers such as TorchRL's
        GymEnv probe optional keywords, e.g. ``frameskip``, that way)."""
        valid = [*option_names(task), "num_workers", "reward_scales"]
        for key in options:
            if key not in valid:
                raise TypeError(
                    f"{type(self).__name__}.__init__() got an unexpected keyword argument {key!r} (task "
                    f"{task!r} takes {valid})"
                )
        return make_env(task, num_envs, image_size, pixels=pixels, **options)

    def _seed(self, seed: int | None) -> None:
        if seed is not None:
            self._env.set_seed(seed)

    def _step_batch(self, actions: np.ndarray, shape: tuple[int, ...]) -> TensorDictBase:
        """Step the PixMCEnv with ``actions`` of the action space's ``shape``."""
        values = np.asarray(actions, dtype=np.float32)
        if values.shape != shape:
            raise ValueError(f"action must have shape {shape}, got {values.shape}")
        action = torch.as_tensor(values.reshape(self._env.num_envs, -1))
        return self._env.step(TensorDict({"action": action}, batch_size=self._env.batch_size))["next"]

    def close(self, **kwargs: Any) -> None:
        if not self._env.is_closed:
            self._env.close()


class PixMCGymEnv(_PixMCAdapter, gymnasium.Env):
    """One PixMC env as a ``gymnasium.Env`` (see the module docstring); ``reset`` starts a new episode."""

    metadata = {"render_modes": []}

    def __init__(self, task: str, image_size: int = 224, pixels: bool = True, **options: Any) -> None:
        self._env = self._make(task, 1, image_size, pixels, options)
        self.observation_space = _single_observation_space(self._env)
        self.action_space = _single_action_space(self._env)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        self._seed(seed)
        td = self._env.reset()
        return _unbatch(_observation(td)), _unbatch(_info(td))

    def step(self, action: np.ndarray):
        td = self._step_batch(action, self.action_space.shape)
        return (
            _unbatch(_observation(td)),
            float(td["reward"].item()),
            bool(td["terminated"].item()),
            bool(td["truncated"].item()),
            _unbatch(_info(td)),
        )


class PixMCVectorEnv(_PixMCAdapter, VectorEnv):
    """``num_envs`` PixMC envs in one batched simulator, as a ``gymnasium.vector.VectorEnv`` (SAME_STEP
    auto-reset; see the module docstring)."""

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.SAME_STEP}

    def __init__(self, task: str, num_envs: int = 1, image_size: int = 224, pixels: bool = True, **options: Any):
        self._env = self._make(task, num_envs, image_size, pixels, options)
        self.num_envs = num_envs
        self.single_observation_space = _single_observation_space(self._env)
        self.single_action_space = _single_action_space(self._env)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)

    def reset(self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None):
        if isinstance(seed, list):
            raise ValueError(f"PixMCVectorEnv shares one generator across its envs: pass one int seed, got {seed}")
        super().reset(seed=seed)
        self._seed(seed)
        td = self._env.reset()
        return _observation(td), _info(td)

    def step(self, actions: np.ndarray):
        td = self._step_batch(actions, self.action_space.shape)
        obs, info = _observation(td), _info(td)
        done = td["done"].reshape(-1).numpy()
        if done.any():
            final = np.full(self.num_envs, None, dtype=object)
            for i in np.flatnonzero(done):
                final[i] = {key: value[i] for key, value in obs.items()}
            fresh = _observation(self._env.reset(TensorDict({"_reset": td["done"]}, batch_size=self._env.batch_size)))
            obs = {
                key: np.where(done.reshape(-1, *[1] * (value.ndim - 1)), fresh[key], value)
                for key, value in obs.items()
            }
            info |= {"final_obs": final, "_final_obs": done}
        return (
            obs,
            td["reward"].reshape(-1).numpy(),
            td["terminated"].reshape(-1).numpy(),
            td["truncated"].reshape(-1).numpy(),
            info,
        )


def _unbatch(values: dict[str, Any]) -> dict[str, Any]:
    """Row 0 of every (1, ...) array in a (nested) dict: the single env's view."""
    return {key: _unbatch(value) if isinstance(value, dict) else value[0] for key, value in values.items()}


def register_all() -> None:
    """Register every PixMC task (``gym_id(name)``) with its single and its batched entry point."""
    for name in sorted(TASKS):
        gymnasium.register(
            id=gym_id(name),
            entry_point=f"{__name__}:PixMCGymEnv",
            vector_entry_point=f"{__name__}:PixMCVectorEnv",
            kwargs={"task": name},
        )


register_all()
