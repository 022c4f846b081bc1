"""The oracle state's named layout: it covers the state exactly, and each named part holds what its name says."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
import torch

from ttt_mc.envs import make_env
from ttt_mc.envs.assets import cabinet
from ttt_mc.envs.state_layout import StateLayout, concatenate_parts
from ttt_mc.envs.tasks import TASKS, reach
from ttt_mc.envs.tasks.pick import GOAL_HEIGHT, OBJECT


@pytest.fixture(scope="module", params=sorted(TASKS))
def stepped_env(request):
    """An env of each task after a reset and a few random steps, with the observation they gave."""
    env = make_env(request.param, 2, pixels=False, seed=1)
    td = env.reset()
    for _ in range(3):
        td = env.step(td.set("action", torch.rand(env.action_spec.shape) * 2 - 1))["next"]
    yield env, td["state"].numpy().astype(np.float64)
    env.close()


def test_layout_covers_the_state_exactly(stepped_env):
    env, state = stepped_env
    layout = env.state_layout
    assert len(set(layout.names)) == len(layout.names)
    slices = [layout[name] for name in layout.names]
    assert slices[0].start == 0 and all(a.stop == b.start for a, b in zip(slices, slices[1:], strict=False))
    assert all(s.stop > s.start for s in slices)
    assert slices[-1].stop == layout.width == state.shape[1] == env.observation_spec["state"].shape[-1]


# The parts each family's scripted controller reads, or whose meaning the checks below pin down.
REQUIRED = {
    "reach": {"joint_pos", "hand_pos", "goal_pos"},
    "cabinet": {"joint_pos", "handle_pos"},
    "pick": {"joint_pos", "object_pos", "height_to_goal"},
    "move": {"joint_pos", "object_pos", "goal_pos"},
}
REACH_HAND = {"franka_reach": reach.FRANKA.hand_point, "kuka_reach": reach.KUKA.hand_point}


def _read_from_the_sim(env) -> dict[str, np.ndarray]:
    """The positions the parts' names promise, read from the simulation itself."""
    sim, dof = env.sim, env.robot.num_dofs
    values = {"joint_pos": env.proprio()[:, :dof], "joint_vel": env.proprio()[:, dof:]}
    values.update({f"{site}_pos": sim.site_pos(site) for site in env.robot.fingertip_sites})
    if env.task.name in REACH_HAND:
        values["hand_pos"] = REACH_HAND[env.task.name](sim)
    if mujoco.mj_name2id(env.model, mujoco.mjtObj.mjOBJ_BODY, "goal") >= 0:
        values["goal_pos"] = sim.mocap_pos("goal")
    if mujoco.mj_name2id(env.model, mujoco.mjtObj.mjOBJ_BODY, OBJECT) >= 0:
        values["object_pos"] = sim.body_pos(OBJECT)
        values["height_to_goal"] = GOAL_HEIGHT - sim.body_pos(OBJECT)[:, 2:]
    if mujoco.mj_name2id(env.model, mujoco.mjtObj.mjOBJ_SITE, cabinet.NAMES.handle_site) >= 0:
        values["handle_pos"] = sim.site_pos(cabinet.NAMES.handle_site)
    return values


def test_named_parts_hold_what_their_names_say(stepped_env):
    env, state = stepped_env
    layout, family = env.state_layout, env.task.name.split("_", 1)[1]
    assert REQUIRED[family] <= set(layout.names)
    values = _read_from_the_sim(env)
    checked = [name for name in layout.names if name in values]
    assert REQUIRED[family] <= set(checked)
    for name in checked:
        np.testing.assert_allclose(state[:, layout[name]], values[name], atol=1e-5, err_msg=name)


def test_difference_parts_are_the_difference_of_their_named_positions(stepped_env):
    env, state = stepped_env
    layout = env.state_layout
    differences = [name for name in layout.names if "_minus_" in name]
    assert differences
    for name in differences:
        a, b = (f"{side}_pos" for side in name.split("_minus_"))
        assert a in layout and b in layout, f"{name}: expected parts {a} and {b} in {layout}"
        np.testing.assert_allclose(state[:, layout[name]], state[:, layout[a]] - state[:, layout[b]], atol=1e-5)


def test_layout_of_parts_matches_their_concatenation():
    parts = [("a_pos", np.ones((2, 3))), ("b", np.zeros((2, 1))), ("c_pos", np.full((2, 2), 2.0))]
    layout, state = StateLayout.of(parts), concatenate_parts(parts)
    assert layout.width == state.shape[1] == 6
    for name, part in parts:
        np.testing.assert_array_equal(state[:, layout[name]], part)


def test_layout_rejects_repeated_names_and_names_an_unknown_one():
    with pytest.raises(ValueError, match=r"repeated: \['a'\]"):
        StateLayout([("a", 3), ("b", 1), ("a", 3)])
    with pytest.raises(KeyError, match=r"no state part 'c'; the parts are \['a', 'b'\]"):
        StateLayout([("a", 3), ("b", 1)])["c"]
