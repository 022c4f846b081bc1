"""The fast paths compute what the straightforward ones do: the state-only path draws nothing and builds no
encoder; threaded physics steps to the same states as one thread."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
import torch
from hydra import compose, initialize_config_dir

from ttt_mc._paths import config_dir
from ttt_mc.envs import make_env
from ttt_mc.envs import render as render_module
from ttt_mc.training import builders, train


def _forbidden(what: str):
    def fail(*args, **kwargs):
        raise AssertionError(f"the state-only path must not {what}")

    return fail


def test_oracle_builds_no_renderer_and_no_encoder(tmp_path, monkeypatch):
    monkeypatch.setattr(mujoco.Renderer, "__init__", _forbidden("create a mujoco.Renderer"))
    monkeypatch.setattr(mujoco.GLContext, "__init__", _forbidden("create a GL context"), raising=False)
    monkeypatch.setattr(render_module.FrameRenderer, "render_rows", _forbidden("render"))
    monkeypatch.setattr(builders, "build_mae_for", _forbidden("build an encoder"))
    monkeypatch.setattr(builders, "build_mae", _forbidden("build an encoder"))
    with initialize_config_dir(str(config_dir()), version_base=None):
        cfg = compose(
            "config",
            overrides=[
                "method=oracle",
                "scale.num_envs=4",
                "scale.horizon=4",
                "scale.iterations=1",
                "scale.physics_threads=auto",
                "ppo.epochs=1",
                "ppo.minibatches=2",
                "progress=false",
            ],
        )
    rows = train(cfg, tmp_path)
    assert rows[-1]["frames"] == 16


def test_threaded_physics_steps_to_the_same_states():
    envs = [make_env("kuka_reach", num_envs=6, pixels=False, seed=3, physics_threads=n) for n in (1, 3)]
    try:
        torch.manual_seed(0)
        actions = 2 * torch.rand(12, 6, envs[0].action_spec.shape[-1]) - 1
        tds = [env.reset() for env in envs]
        for action in actions:
            tds = [env.step(td.set("action", action))["next"] for env, td in zip(envs, tds, strict=True)]
        np.testing.assert_array_equal(envs[0].sim._qpos, envs[1].sim._qpos)
        assert torch.equal(tds[0]["state"], tds[1]["state"])
    finally:
        for env in envs:
            env.close()


@pytest.mark.parametrize("value", [0, -1, "all", 1.5, True])
def test_bad_thread_counts_name_the_value(value):
    with pytest.raises(ValueError, match="physics_threads"):
        make_env("franka_reach", num_envs=2, pixels=False, physics_threads=value)
