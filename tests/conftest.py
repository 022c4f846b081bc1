"""Headless rendering for every test, and no env left open by a test (even one that fails half way)."""

import os

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")


@pytest.fixture(autouse=True)
def close_envs_left_open(monkeypatch):
    """Close every PixMCEnv the test created when it ends: render workers and GL contexts do not pile up."""
    from ttt_mc.envs.pixmc_env import PixMCEnv

    created = []
    original_init = PixMCEnv.__init__

    def tracking_init(self, *args, **kwargs):
        original_init(self, *args, **kwargs)
        created.append(self)

    monkeypatch.setattr(PixMCEnv, "__init__", tracking_init)
    yield
    for env in created:
        env.close()
