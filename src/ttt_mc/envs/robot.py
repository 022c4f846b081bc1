"""What a task needs to know about a robot, independent of how its MJCF was built."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class RobotDescription:
    """Names and joint data of a robot added to an ``mujoco.MjSpec`` by a robot builder.

    The tuple order of ``joint_names`` is the DOF order of actions and proprioception (PixMC's order).
    """

    name: str
    joint_names: tuple[str, ...]
    actuator_names: tuple[str, ...]
    default_qpos: tuple[float, ...]
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    speed_scale: tuple[float, ...]
    camera: str
    fingertip_sites: tuple[str, ...]
    arm_link_bodies: tuple[str, ...]

    def __post_init__(self) -> None:
        n = len(self.joint_names)
        for field in ("actuator_names", "default_qpos", "lower", "upper", "speed_scale"):
            if len(getattr(self, field)) != n:
                raise ValueError(f"{self.name}: {field} has {len(getattr(self, field))} entries, expected {n}")

    @property
    def num_dofs(self) -> int:
        return len(self.joint_names)
