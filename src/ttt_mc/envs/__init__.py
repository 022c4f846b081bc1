"""PixMC tasks re-created in MuJoCo, as batched TorchRL envs.

    env = make_env("franka_reach", num_envs=16, image_size=112, num_workers=2, seed=0)
    td = env.reset()            # pixels (N,3,H,W) uint8, proprio, state, success
    td = env.rand_step(td)      # action (N,A) in [-1,1] -> reward, done/terminated/truncated, success

Layout: ``assets/`` (MjSpec builders: robots, shared scene, props), ``tasks/`` (one file per task family, one
builder per family turning a per-robot parameter block into a ``TaskSpec``), ``sim.py`` (``BatchSim`` on
``mujoco.batch.Batch``), ``render.py`` (in-process or worker-process rendering), ``pixmc_env.py`` (the TorchRL
env), ``state_layout.py`` (the oracle state's named parts), ``factory.py`` (``make_env``), ``gym.py`` (Gymnasium
registration, on import), ``scripted/`` (controllers that solve the tasks from the oracle state), ``constants.py``.

How to add a task (e.g. franka_pick in tasks/pick.py):
1. Write props builders in ``assets/`` (``add_*(spec)``; give per-env randomised things a joint or a mocap
   body, since renderers only see qpos and mocap poses).
2. In the family file write a builder ``<family>_task(robot)`` returning a ``TaskSpec`` (see tasks/base.py):
   ``add_robot`` (e.g. ``add_franka``), ``add_props``, ``episode_length``, ``reset_props(sim, ids, rng)``,
   ``reward_terms`` (unscaled, named as in the spec) and ``reward_scales`` (one number per term), ``success``
   (per-step condition), ``success_rule`` (HOLD or ANY), ``failure`` (extra termination), ``task_state_parts``
   (the oracle features after the proprio prefix, as named parts: the env's ``state_layout`` is read off them on
   the compiled scene, and the scripted controllers read the state by these names). What differs between
   robots goes into a frozen per-robot dataclass the builder takes (see ``reach.ReachRobot``).
3. Export ``TASKS = {spec.name: spec, ...}`` from the family file and merge it in ``tasks/__init__.py``.
   Names are snake_case (robot_task): franka_reach, franka_cabinet, ..., kuka_move (also the Hydra names).
A new robot builder returns a ``RobotDescription`` (robot.py) and reuses ``assets/spec_utils`` collision bits.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ttt_mc.envs.robot import RobotDescription

if TYPE_CHECKING:
    from ttt_mc.envs.factory import make_env
    from ttt_mc.envs.pixmc_env import PixMCEnv

__all__ = ["TASK_NAMES", "PixMCEnv", "RobotDescription", "make_env"]


def __getattr__(name: str):
    """Lazy exports: render workers import ``ttt_mc.envs.render`` without paying for torch/torchrl."""
    if name == "make_env":
        from ttt_mc.envs.factory import make_env

        return make_env
    if name == "PixMCEnv":
        from ttt_mc.envs.pixmc_env import PixMCEnv

        return PixMCEnv
    if name == "TASK_NAMES":
        from ttt_mc.envs.tasks import TASKS

        return tuple(sorted(TASKS))
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
