"""A short GIF of one evaluation episode: the wrist camera (what the policy sees) beside the overview camera."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image
from tensordict import TensorDictBase
from torchrl.envs import EnvBase

from ttt_mc.envs.constants import CONTROL_DT


class EpisodeRecorder:
    """``run_episodes(..., on_step=recorder)``: frames of env 0's first episode, every ``stride``-th step.

    Both views are rendered at ``size`` from the scene's cameras (the wrist one is the policy's camera, at a
    size a reader can see). The step that ends the episode is not drawn: by then the env has already reset.
    """

    def __init__(self, env: EnvBase, size: int = 128, stride: int = 2) -> None:
        if size <= 0 or stride <= 0:
            raise ValueError(f"gif size and stride must be positive, got size={size!r}, stride={stride!r}")
        self.env = getattr(env, "base_env", env)
        self.size, self.stride = size, stride
        self.frames: list[np.ndarray] = []
        self.steps = 0
        self.finished = False

    def __call__(self, td: TensorDictBase) -> None:
        if self.finished:
            return
        if bool(td["next", "done"][0]):
            self.finished = True
            return
        if self.steps % self.stride == 0:
            wrist = self.env.render_camera(self.env.robot.camera, self.size)
            overview = self.env.render_camera("overview", self.size)
            self.frames.append(np.concatenate([wrist, overview], axis=1))
        self.steps += 1

    def save(self, path: str | Path) -> Path:
        """Write the frames as a looping GIF played at real time."""
        if not self.frames:
            raise RuntimeError("no frames recorded: run an episode with this recorder as on_step first")
        images = [Image.fromarray(frame) for frame in self.frames]
        duration_ms = round(1000 * CONTROL_DT * self.stride)
        images[0].save(path, save_all=True, append_images=images[1:], duration=duration_ms, loop=0, optimize=True)
        return Path(path)
