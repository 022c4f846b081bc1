"""A MuJoCo instability in one env ends and restarts that env only; a non-finite action is an error."""

import numpy as np
import pytest
import torch
from tensordict import TensorDict

from ttt_mc.envs import make_env
from ttt_mc.envs.assets.franka import DEFAULT_QPOS
from ttt_mc.envs.constants import RESET_NOISE

BROKEN = 2


def _step(env, action: np.ndarray) -> TensorDict:
    td = TensorDict({"action": torch.as_tensor(action, dtype=torch.float32)}, batch_size=env.batch_size)
    return env.step(td)["next"]


@pytest.fixture
def twins(tmp_path, monkeypatch):
    """Two identical 4-env franka_pick batches (MuJoCo writes MUJOCO_LOG.TXT into the cwd on a warning)."""
    monkeypatch.chdir(tmp_path)
    envs = [make_env("franka_pick", 4, pixels=False, seed=0) for _ in range(2)]
    yield envs
    for env in envs:
        env.close()


@pytest.mark.parametrize("field, value", [("qvel", 1e30), ("qpos", np.nan), ("qvel", np.inf)])
def test_an_unstable_env_is_reset_and_flagged_alone(twins, field, value):
    healthy, broken = twins
    rng = np.random.default_rng(0)
    actions = [rng.uniform(-1, 1, (4, 9)) for _ in range(6)]
    for env in twins:
        env.reset()
        for action in actions[:3]:
            _step(env, action)
    broken.sim.batch.bind(field)[BROKEN, :3] = value
    a, b = _step(healthy, actions[3]), _step(broken, actions[3])

    others = [i for i in range(4) if i != BROKEN]
    assert b["unstable"].squeeze(1).tolist() == [i == BROKEN for i in range(4)]
    assert not a["unstable"].any()
    for key in ("state", "reward", "done", "success"):
        assert torch.equal(a[key][others], b[key][others]), key
    torch.testing.assert_close(a["reward_terms"][others], b["reward_terms"][others], rtol=0, atol=0)
    # the broken env: episode over (truncated, not terminated), no reward, a fresh episode already started
    assert b["truncated"][BROKEN] and b["done"][BROKEN] and not b["terminated"][BROKEN]
    assert b["reward"][BROKEN] == 0 and all(term[BROKEN] == 0 for term in b["reward_terms"].values())
    assert broken._progress[BROKEN] == 0 and (broken._progress[others] == 4).all()
    q = broken.sim.q[BROKEN]
    assert np.isfinite(b["state"]).all() and np.all(np.abs(q - np.asarray(DEFAULT_QPOS)) <= RESET_NOISE + 1e-9)
    # the batch carries on: the next step is stable everywhere and the others still match their twins
    a, b = _step(healthy, actions[4]), _step(broken, actions[4])
    assert not b["unstable"].any() and torch.equal(a["state"][others], b["state"][others])


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_a_non_finite_action_names_its_rows(bad):
    env = make_env("franka_reach", 3, pixels=False, seed=0)
    try:
        env.reset()
        action = np.zeros((3, 9))
        action[1, 4] = bad
        with pytest.raises(ValueError, match=r"NaN or infinite entries in env row\(s\) \[1\]"):
            _step(env, action)
    finally:
        env.close()
