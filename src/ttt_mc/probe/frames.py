"""Held-out wrist frames with what a policy must read from them: is the task's object in view, where, and the task
state.

What counts as the object is the task's (``TaskSpec.view_targets``: Reach's goal sphere, Pick's and Move's object,
Cabinet's drawer handle, Move's goal sphere too). Its image position comes from the camera itself
(``envs.camera.project_to_image``: the wrist camera's pose and ``fovy``, a pinhole projection); it counts as in
view when its centre projects inside the image from in front of the camera, and the projected diameter of its
bounding sphere (``ViewTarget.bounding_sphere``: exact for the goal sphere, the cube's diagonal, about the handle's
length; inf with the camera inside it, the hand at the handle) says how many patches it covers. Actions mix the
task's scripted controller with uniform random ones, per env and step, so that the hand both wanders and homes in
on the object (heads for the goal, the cube, the handle): the object is in view in a fair share of frames, at many
positions.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from ttt_mc.envs.camera import project_to_image, projected_diameter
from ttt_mc.envs.pixmc_env import PixMCEnv
from ttt_mc.envs.scripted import scripted_random_rollout
from ttt_mc.envs.tasks.base import TaskSpec, ViewTarget


@dataclass
class ProbeFrames:
    """uint8 ``pixels`` (N, 3, H, W) and float targets of the probed object: ``in_view`` (N, 1), ``target_uv``
    (N, 2) in image widths (0..1 inside the image, meaningful where in view), ``target_diameter`` (N, 1) its
    projected diameter in image widths, and ``task_state`` (N, S); ``env_index`` (N,) says which env produced each
    frame (to split by env, since one env's frames are correlated)."""

    pixels: torch.Tensor
    in_view: torch.Tensor
    target_uv: torch.Tensor
    target_diameter: torch.Tensor
    task_state: torch.Tensor
    env_index: torch.Tensor

    def __len__(self) -> int:
        return len(self.pixels)

    def subset(self, mask: torch.Tensor) -> ProbeFrames:
        return ProbeFrames(*(getattr(self, f)[mask] for f in self.__dataclass_fields__))

    def repeated(self, times: int) -> ProbeFrames:
        """The frames ``times`` over, one copy after the other."""
        return ProbeFrames(*(torch.cat([getattr(self, f)] * times) for f in self.__dataclass_fields__))


def view_target(task: TaskSpec, name: str | None = None) -> tuple[str, ViewTarget]:
    """The task's view target ``name`` with its name; ``None``: the task's first, its object."""
    targets = task.view_targets
    if name is None:
        return next(iter(targets.items()))
    if name not in targets:
        raise ValueError(f"target={name!r}: task {task.name!r} shows no such thing; expected one of {list(targets)}")
    return name, targets[name]


def collect_probe_frames(
    env: PixMCEnv,
    count: int,
    scripted_prob: float = 0.5,
    every: int = 4,
    target: str | None = None,
    seed: int = 0,
) -> ProbeFrames:
    """``count`` frames from ``env``, one every ``every`` steps per env; actions scripted with ``scripted_prob``
    (:func:`~ttt_mc.envs.scripted.scripted_random_rollout`). ``target`` names which of the task's view targets
    is projected (``None``: the task's object, its first)."""
    rollout = scripted_random_rollout(env, scripted_prob, every, seed)
    if count <= 0:
        raise ValueError(f"count must be positive, got {count}")
    _, shown = view_target(env.task, target)
    local_centre, radius = shown.bounding_sphere(env.model)
    task_dims = slice(2 * env.robot.num_dofs, None)
    fields = ("pixels", "in_view", "uv", "diameter", "task_state", "env_index")
    parts: dict[str, list] = {name: [] for name in fields}
    for td in rollout:
        centre = env.sim.body_pos(shown.body) + env.sim.body_xmat(shown.body) @ local_centre
        uv, in_view = project_to_image(env.sim, env.robot.camera, centre)
        diameter = projected_diameter(env.sim, env.robot.camera, centre, radius)
        parts["pixels"].append(td["pixels"].clone())
        parts["uv"].append(torch.as_tensor(uv, dtype=torch.float32))
        parts["in_view"].append(torch.as_tensor(in_view, dtype=torch.float32).unsqueeze(1))
        parts["diameter"].append(torch.as_tensor(diameter, dtype=torch.float32).unsqueeze(1))
        parts["task_state"].append(td["state"][:, task_dims].clone())
        parts["env_index"].append(torch.arange(env.num_envs))
        if sum(len(p) for p in parts["pixels"]) >= count:
            break
    return ProbeFrames(*(torch.cat(parts[k])[:count] for k in fields))
