"""The generic TaskSpec hooks, on a toy task with a free-jointed cube (the pattern Pick/Move use)."""

import dataclasses

import mujoco
import numpy as np
import torch
from tensordict import TensorDict

from ttt_mc.envs.assets.scene import add_table
from ttt_mc.envs.assets.spec_utils import ENV_CONAFFINITY, ENV_CONTYPE
from ttt_mc.envs.pixmc_env import PixMCEnv
from ttt_mc.envs.tasks.base import SuccessRule
from ttt_mc.envs.tasks.reach import FRANKA_REACH

CUBE_START = (0.5, 0.0, 0.4225)


def _add_cube(spec: mujoco.MjSpec) -> None:
    add_table(spec)
    body = spec.worldbody.add_body(name="cube", pos=list(CUBE_START))
    body.add_freejoint(name="cube_joint")
    body.add_geom(
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[0.0225] * 3,
        rgba=[0, 0.447, 0.741, 1],
        contype=ENV_CONTYPE,
        conaffinity=ENV_CONAFFINITY,
        mass=0.1,
    )


def _reset_cube(sim, ids, rng):
    pose = np.tile([*CUBE_START, 1.0, 0.0, 0.0, 0.0], (len(ids), 1))
    pose[:, 1] = rng.uniform(-0.2, 0.2, len(ids))
    sim.set_joint_qpos("cube_joint", ids, pose)


TOY = dataclasses.replace(
    FRANKA_REACH,
    name="ToyCube",
    add_props=_add_cube,
    reset_props=_reset_cube,
    reward_terms={"height": lambda sim, a: sim.body_pos("cube")[:, 2]},
    reward_scales={"height": 1.0},
    success=lambda sim: sim.body_pos("cube")[:, 1] > 0.0,
    success_rule=SuccessRule.ANY,
    failure=lambda sim: sim.body_pos("cube")[:, 2] < 0.3,
    task_state_parts=lambda sim: [("cube_pos", sim.body_pos("cube")), ("cube_quat", sim.body_quat("cube"))],
)


def _zero_step(env):
    return env.step(TensorDict({"action": torch.zeros(env.num_envs, 9)}, batch_size=env.batch_size))["next"]


def test_free_joint_reset_any_success_and_failure_hook():
    env = PixMCEnv(TOY, num_envs=8, image_size=32, seed=0)
    td = env.reset()
    cube = env.sim.body_pos("cube")
    np.testing.assert_allclose(td["state"][:, 18:21].numpy(), cube, atol=1e-6)
    assert cube[:, 1].std() > 0.05 and np.allclose(cube[:, 2], CUBE_START[2])
    out = _zero_step(env)
    np.testing.assert_array_equal(out["success"].numpy().ravel(), cube[:, 1] > 0)  # ANY: true at once
    np.testing.assert_allclose(out["reward"].numpy().ravel(), env.sim.body_pos("cube")[:, 2], rtol=1e-5)
    assert not out["terminated"].any()
    drop = np.tile([0.5, 0.6, 0.2, 1.0, 0.0, 0.0, 0.0], (1, 1))  # off the table: falls under gravity
    env.sim.set_joint_qpos("cube_joint", np.array([0]), drop)
    env.sim.forward(np.array([0]))
    terminated = [bool(_zero_step(env)["terminated"][0]) for _ in range(3)]
    assert terminated[-1] and not _zero_step(env)["terminated"][1:].any()
    env.close()
