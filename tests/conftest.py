"""Headless rendering for every test: MuJoCo reads MUJOCO_GL when it is first imported."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")  # as the CLI: torch's idle threads sleep beside render workers
