"""TTT-MC: test-time training of a masked-autoencoder vision encoder inside a pixel PPO controller.

Sub-packages, imported one way only:
``envs`` (MuJoCo PixMC tasks) and ``models`` (ViT, MAE, policy modules) know nothing of each other;
``ttt`` (the test-time-training hook) uses ``models``; ``training`` joins all three.

``import ttt_mc`` has no side effects and imports nothing heavy: the names below load their sub-package on
first use, so ``from ttt_mc import build_mae`` never touches MuJoCo or OpenGL.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from ttt_mc.envs import make_env
    from ttt_mc.models import build_encoder, build_mae
    from ttt_mc.models.policy import FrozenFeatureExtractor
    from ttt_mc.ttt import TTTHook, TTTSettings

__version__ = "0.1.0"

LAZY_EXPORTS = {
    "make_env": "ttt_mc.envs",
    "build_encoder": "ttt_mc.models",
    "build_mae": "ttt_mc.models",
    "FrozenFeatureExtractor": "ttt_mc.models.policy",
    "TTTHook": "ttt_mc.ttt",
    "TTTSettings": "ttt_mc.ttt",
}

__all__ = ["FrozenFeatureExtractor", "TTTHook", "TTTSettings", "__version__", "build_encoder", "build_mae", "make_env"]


def __getattr__(name: str) -> object:
    if name in LAZY_EXPORTS:
        return getattr(import_module(LAZY_EXPORTS[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
