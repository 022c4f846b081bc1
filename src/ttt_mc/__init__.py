"""TTT-MC: test-time training of a masked-autoencoder vision encoder inside a pixel PPO controller.

Sub-packages, imported one way only:
``envs`` (MuJoCo PixMC tasks) and ``models`` (ViT, MAE, policy modules) know nothing of each other;
``ttt`` (the test-time-training hook) uses ``models``; ``training`` joins all three.
"""

import os

# MuJoCo picks its OpenGL backend when it is first imported (torchrl imports it too): headless EGL by default.
os.environ.setdefault("MUJOCO_GL", "egl")

__version__ = "0.1.0"
