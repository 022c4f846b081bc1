"""Held-out wrist frames with what a policy must read from them: is the goal in view, where, and the task state.

The goal's image position comes from the camera itself (``envs.camera.project_to_image``: the wrist camera's
pose and ``fovy``, a pinhole projection); the goal counts as in view when its centre projects inside the image
from in front of the camera, and its projected diameter says how many patches it covers. Actions mix
the scripted reaching controller with uniform random ones, per env and step, so that the hand both wanders
and homes in on the goal: the goal is in view in a fair share of frames, at many positions.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import torch

from ttt_mc.envs.camera import project_to_image, projected_diameter
from ttt_mc.envs.pixmc_env import PixMCEnv
from ttt_mc.envs.scripted import scripted_random_rollout


@dataclass
class ProbeFrames:
    """uint8 ``pixels`` (N, 3, H, W) and float targets: ``in_view`` (N, 1), ``goal_uv`` (N, 2) in image widths
    (0..1 inside the image, meaningful where in view), ``goal_diameter`` (N, 1) the goal's projected diameter in
    image widths, ``task_state`` (N, S); ``env_index`` (N,) says which env produced each frame (to split by env,
    since one env's frames are correlated)."""

    pixels: torch.Tensor
    in_view: torch.Tensor
    goal_uv: torch.Tensor
    goal_diameter: torch.Tensor
    task_state: torch.Tensor
    env_index: torch.Tensor

    def __len__(self) -> int:
        return len(self.pixels)

    def subset(self, mask: torch.Tensor) -> ProbeFrames:
        return ProbeFrames(*(getattr(self, f)[mask] for f in self.__dataclass_fields__))


def collect_probe_frames(
    env: PixMCEnv,
    count: int,
    scripted_prob: float = 0.5,
    every: int = 4,
    goal_body: str = "goal",
    seed: int = 0,
) -> ProbeFrames:
    """``count`` frames from ``env``, one every ``every`` steps per env; actions scripted with ``scripted_prob``
    (:func:`~ttt_mc.envs.scripted.scripted_random_rollout`).

    ``goal_body`` names the body whose position is projected (the reach tasks' goal sphere: its first geom, a
    sphere, gives the projected diameter).
    """
    rollout = scripted_random_rollout(env, scripted_prob, every, seed)
    if count <= 0:
        raise ValueError(f"count must be positive, got {count}")
    if mujoco.mj_name2id(env.model, mujoco.mjtObj.mjOBJ_BODY, goal_body) < 0:
        raise ValueError(f"task {env.task.name!r} has no body {goal_body!r} to probe for")
    radius = _sphere_radius(env.model, goal_body)
    task_dims = slice(2 * env.robot.num_dofs, None)
    fields = ("pixels", "in_view", "uv", "diameter", "task_state", "env_index")
    parts: dict[str, list] = {name: [] for name in fields}
    for td in rollout:
        centre = env.sim.body_pos(goal_body)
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


def _sphere_radius(model: mujoco.MjModel, body: str) -> float:
    """The radius of ``body``'s first geom, which must be a sphere."""
    geom = model.body_geomadr[model.body(body).id]
    if geom < 0 or model.geom_type[geom] != mujoco.mjtGeom.mjGEOM_SPHERE:
        raise ValueError(f"body {body!r} must carry a sphere (its first geom) to give the goal's projected size")
    return float(model.geom_size[geom, 0])
