"""Small MjSpec helpers shared by the robot and scene builders."""

from __future__ import annotations

import math
from collections.abc import Sequence

import mujoco

# Collision bits: robot geoms (ROBOT) touch the world and props (ENV) but not each other, which matches
# PixMC's Franka collision filter (no self-collision). Props and fixtures touch everything.
ROBOT_CONTYPE, ROBOT_CONAFFINITY = 2, 1
ENV_CONTYPE, ENV_CONAFFINITY = 1, 3


def rpy_to_quat(roll: float, pitch: float, yaw: float) -> list[float]:
    """URDF rpy (fixed-axis x, y, z; R = Rz Ry Rx) as a MuJoCo (w, x, y, z) quaternion."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return [
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    ]


def add_default(spec: mujoco.MjSpec, name: str, parent: mujoco.MjsDefault | None = None) -> mujoco.MjsDefault:
    """A named default class (Menagerie style), child of ``parent`` or of the root class."""
    return spec.add_default(name, parent if parent is not None else spec.default)


def set_rgba(default: mujoco.MjsDefault, rgba: Sequence[float]) -> None:
    default.geom.rgba = list(rgba)


def add_contact_sensor(spec: mujoco.MjSpec, name: str, body: str) -> None:
    """Sensor counting the contacts of ``body`` (1 value, 'found'); needs only the position stage."""
    spec.add_sensor(
        name=name,
        type=mujoco.mjtSensor.mjSENS_CONTACT,
        objtype=mujoco.mjtObj.mjOBJ_BODY,
        objname=body,
        intprm=[1, 1, 1],  # dataspec = found, reduce = mindist, num = 1
    )
