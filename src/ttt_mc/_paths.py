"""Where the Hydra configuration lives, installed or in a source checkout, and the Hydra version it is read as."""

from __future__ import annotations

from pathlib import Path

HYDRA_VERSION_BASE = "1.3"  # every command and every compose() reads conf/ with Hydra 1.3's defaults


def config_dir() -> Path:
    """The ``conf/`` directory: shipped inside the wheel as ``ttt_mc/conf``, or the checkout's top-level one."""
    packaged = Path(__file__).resolve().parent / "conf"
    if packaged.is_dir():
        return packaged
    checkout = Path(__file__).resolve().parents[2] / "conf"
    if checkout.is_dir():
        return checkout
    raise FileNotFoundError(f"ttt_mc configuration not found at {packaged} or {checkout}")
