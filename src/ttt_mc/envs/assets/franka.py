"""Franka Emika Panda + two-finger hand, written for this project from public kinematic data.

Kinematics (joint origins, axes, limits) follow the franka_description URDF that PixMC loads, so link frames,
grasp points and the wrist camera sit where the spec puts them (FK checkpoints in docs/pixmc_spec.md §8).
Geometry is ours and approximate: a few capsules/boxes per link (low triangle count, fast to render on CPU),
sized to look like the real arm. Link masses are approximate franka_ros values; inertias come from the geoms.
No mesh or model file of a third party is used.

Body/joint names keep the URDF names (``panda_link0``.. ``panda_hand``, ``panda_joint1``..), so code reads
like
the spec. Differences from Isaac Gym's Franka: the finger drive gains (see constants.py), and contact-based
(not force-based) arm-collision detection.
"""

from __future__ import annotations

import math

import mujoco

from ttt_mc.envs import constants as C
from ttt_mc.envs.assets.spec_utils import (
    ROBOT_CONAFFINITY,
    ROBOT_CONTYPE,
    add_default,
    rpy_to_quat,
    set_rgba,
)
from ttt_mc.envs.robot import RobotDescription

HALF_PI = math.pi / 2

ARM_LOWER = (-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973)
ARM_UPPER = (2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973)
FINGER_RANGE = (0.0, 0.04)
DEFAULT_QPOS = (1.157, -1.066, -0.155, -2.239, -1.841, 1.003, 0.469, 0.035, 0.035)
SPEED_SCALE = (1.0,) * 7 + (0.1, 0.1)

# (origin xyz, origin rpy) of panda_joint1..7 in the parent link frame (URDF); every axis is the local z.
ARM_JOINT_ORIGINS = (
    ((0.0, 0.0, 0.333), (0.0, 0.0, 0.0)),
    ((0.0, 0.0, 0.0), (-HALF_PI, 0.0, 0.0)),
    ((0.0, -0.316, 0.0), (HALF_PI, 0.0, 0.0)),
    ((0.0825, 0.0, 0.0), (HALF_PI, 0.0, 0.0)),
    ((-0.0825, 0.384, 0.0), (-HALF_PI, 0.0, 0.0)),
    ((0.0, 0.0, 0.0), (HALF_PI, 0.0, 0.0)),
    ((0.088, 0.0, 0.0), (HALF_PI, 0.0, 0.0)),
)
FLANGE_Z = 0.107  # panda_link8 / panda_hand offset along link7 z
HAND_YAW = -math.pi / 4
FINGER_Z = 0.0584  # finger joint origins in the hand frame
GRASP_OFFSET = (0.0, 0.0, 0.045)  # docs/pixmc_spec.md §1.7, in each finger frame

LINK_MASSES = (3.06, 2.74, 2.74, 2.38, 2.38, 2.74, 1.55, 0.54)  # approximate (franka_ros inertials)
HAND_MASS, FINGER_MASS = 0.73, 0.015

# Capsule segments (fromto, radius) per link in the link frame: ours, sized from the real arm's silhouette.
LINK_CAPSULES: tuple[tuple[tuple[tuple[float, ...], float], ...], ...] = (
    (((0.0, 0.0, 0.03), (0.0, 0.0, 0.14)), 0.075),  # link0 column (plus a foot box, below)
    ((((0.0, 0.0, -0.19), (0.0, 0.0, -0.03)), 0.06),),  # link1 vertical column
    ((((0.0, 0.0, -0.06), (0.0, 0.0, 0.06)), 0.06), (((0.0, 0.0, 0.0), (0.0, -0.15, 0.0)), 0.06)),  # link2
    ((((0.0, 0.0, -0.17), (0.0, 0.0, 0.0)), 0.06), (((0.0, 0.0, 0.0), (0.0825, 0.0, 0.0)), 0.055)),  # link3
    ((((0.0, 0.0, -0.055), (0.0, 0.0, 0.055)), 0.055), (((0.0, 0.0, 0.0), (-0.0825, 0.1, 0.0)), 0.055)),
    ((((0.0, 0.0, -0.28), (0.0, 0.0, -0.05)), 0.05), (((0.0, 0.0, -0.05), (0.0, 0.0, 0.0)), 0.055)),
    ((((0.0, 0.0, -0.06), (0.0, 0.0, 0.03)), 0.055), (((0.0, 0.0, 0.0), (0.088, 0.0, 0.0)), 0.045)),
    ((((0.0, 0.0, -0.03), (0.0, 0.0, 0.085)), 0.045),),  # link7 (to the flange)
)
LINK0_FOOT = ((-0.05, 0.0, 0.03), (0.11, 0.09, 0.03))  # box pos, half-sizes

# Hand and fingers (frames as in the URDF). Sizes are ours; the housing top edge (x = 0.02, z = 0.0615) is
# what the wrist camera sees as the light band at the bottom of the image (reference frames: docs/pixmc_spec.md
# §1.6).
HAND_BOX = ((0.0, 0.0, 0.031), (0.02, 0.1, 0.0305))
HAND_MOUNT = ((0.0, 0.0, 0.005), (0.04, 0.005))  # cylinder pos, (radius, half-length)
FINGER_BOX = ((0.0, 0.014, 0.0265), (0.0105, 0.01, 0.0265))
PAD_BOX = ((0.0, 0.002, 0.044), (0.009, 0.002, 0.008))  # wrist-view pad rows 153-196 (reference 154-196)

LINK_RGBA = (0.93, 0.93, 0.93, 1.0)
HAND_RGBA = (0.9, 0.9, 0.9, 1.0)
FINGER_RGBA = (67 / 255, 67 / 255, 67 / 255, 1.0)  # reference finger bodies are dark grey
PAD_RGBA = (19 / 255, 19 / 255, 19 / 255, 1.0)  # reference pads are near-black

CAMERA_NAME = "wrist"
CAMERA_POS = (0.04, 0.0, 0.045)
CAMERA_XYAXES = (0.0, 1.0, 0.0, 1.0, 0.0, 0.0)


def _defaults(spec: mujoco.MjSpec) -> dict[str, mujoco.MjsDefault]:
    """Menagerie-style classes: 'panda' (joints, actuators, collision bits) and per-part geom classes."""
    panda = add_default(spec, "panda")
    panda.joint.armature = C.FRANKA_ARM_ARMATURE
    panda.geom.contype, panda.geom.conaffinity = ROBOT_CONTYPE, ROBOT_CONAFFINITY
    panda.geom.friction = list(C.FRICTION)
    classes = {"panda": panda}
    for name, rgba in (("link", LINK_RGBA), ("hand", HAND_RGBA), ("finger", FINGER_RGBA)):
        classes[name] = add_default(spec, f"panda_{name}", panda)
        set_rgba(classes[name], rgba)
    classes["pad"] = add_default(spec, "panda_pad", panda)
    set_rgba(classes["pad"], PAD_RGBA)
    classes["pad"].geom.friction = list(C.PAD_FRICTION)
    finger_joint = add_default(spec, "panda_finger_joint", panda)
    finger_joint.joint.armature = C.FRANKA_FINGER_ARMATURE
    classes["finger_joint"] = finger_joint
    return classes


def _capsules(body: mujoco.MjsBody, segments, mass: float, default: mujoco.MjsDefault) -> None:
    """Add capsule geoms sharing the body's mass evenly (inertia then follows from the shapes)."""
    for fromto, radius in segments:
        body.add_geom(
            default=default,
            type=mujoco.mjtGeom.mjGEOM_CAPSULE,
            fromto=[*fromto[0], *fromto[1]],
            size=[radius, 0, 0],
            mass=mass / len(segments),
        )


def _add_arm(spec: mujoco.MjSpec, cls: dict[str, mujoco.MjsDefault]) -> mujoco.MjsBody:
    """panda_link0..7 with panda_joint1..7; returns link7."""
    link0 = spec.worldbody.add_body(
        name="panda_link0", pos=list(C.ROBOT_BASE_POS), quat=list(C.ROBOT_BASE_QUAT), gravcomp=1.0
    )
    _capsules(link0, [LINK_CAPSULES[0]], LINK_MASSES[0] * 0.6, cls["link"])
    link0.add_geom(
        default=cls["link"],
        type=mujoco.mjtGeom.mjGEOM_BOX,
        pos=list(LINK0_FOOT[0]),
        size=list(LINK0_FOOT[1]),
        mass=LINK_MASSES[0] * 0.4,
    )
    parent = link0
    for i, (xyz, rpy) in enumerate(ARM_JOINT_ORIGINS, start=1):
        link = parent.add_body(name=f"panda_link{i}", pos=list(xyz), quat=rpy_to_quat(*rpy), gravcomp=1.0)
        link.add_joint(
            default=cls["panda"],
            name=f"panda_joint{i}",
            type=mujoco.mjtJoint.mjJNT_HINGE,
            axis=[0, 0, 1],
            range=[ARM_LOWER[i - 1], ARM_UPPER[i - 1]],
        )
        _capsules(link, LINK_CAPSULES[i], LINK_MASSES[i], cls["link"])
        parent = link
    return parent


def _add_hand(spec: mujoco.MjSpec, link7: mujoco.MjsBody, cls: dict[str, mujoco.MjsDefault]) -> None:
    """panda_hand (fixed to link7), the wrist camera, and the two independently driven fingers."""
    hand = link7.add_body(name="panda_hand", pos=[0, 0, FLANGE_Z], quat=rpy_to_quat(0, 0, HAND_YAW), gravcomp=1.0)
    hand.add_geom(
        default=cls["hand"],
        type=mujoco.mjtGeom.mjGEOM_BOX,
        pos=list(HAND_BOX[0]),
        size=list(HAND_BOX[1]),
        mass=HAND_MASS * 0.9,
    )
    hand.add_geom(
        default=cls["hand"],
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        pos=list(HAND_MOUNT[0]),
        size=[*HAND_MOUNT[1], 0],
        mass=HAND_MASS * 0.1,
    )
    hand.add_camera(name=CAMERA_NAME, pos=list(CAMERA_POS), fovy=C.FRANKA_CAMERA_FOVY)
    hand.cameras[-1].alt.type = mujoco.mjtOrientation.mjORIENTATION_XYAXES
    hand.cameras[-1].alt.xyaxes = list(CAMERA_XYAXES)
    # The right finger frame is turned 180 deg about z, so both fingers slide along their local +y and share
    # geometry; the grasp offset (0, 0, 0.045) has no x/y part, so it is unaffected.
    for side, quat in (("left", [1, 0, 0, 0]), ("right", [0, 0, 0, 1])):
        finger = hand.add_body(name=f"panda_{side}finger", pos=[0, 0, FINGER_Z], quat=quat, gravcomp=1.0)
        finger.add_joint(
            default=cls["finger_joint"],
            name=f"panda_finger_joint{1 if side == 'left' else 2}",
            type=mujoco.mjtJoint.mjJNT_SLIDE,
            axis=[0, 1, 0],
            range=list(FINGER_RANGE),
        )
        finger.add_geom(
            default=cls["finger"],
            type=mujoco.mjtGeom.mjGEOM_BOX,
            pos=list(FINGER_BOX[0]),
            size=list(FINGER_BOX[1]),
            mass=FINGER_MASS * 0.8,
        )
        finger.add_geom(
            default=cls["pad"],
            type=mujoco.mjtGeom.mjGEOM_BOX,
            pos=list(PAD_BOX[0]),
            size=list(PAD_BOX[1]),
            mass=FINGER_MASS * 0.2,
        )
        finger.add_site(name=f"{side}_grasp", pos=list(GRASP_OFFSET), size=[0.005, 0, 0], group=4)


def _add_actuators(spec: mujoco.MjSpec, cls: dict[str, mujoco.MjsDefault], joints: tuple[str, ...]) -> None:
    """Joint position drives: force = kp (target - q) - kd qdot, clamped to the effort limit
    (docs/pixmc_spec.md §1.3)."""
    gains = [(C.FRANKA_ARM_KP, C.FRANKA_ARM_KD, e) for e in C.FRANKA_ARM_EFFORT]
    gains += [(C.FRANKA_FINGER_KP, C.FRANKA_FINGER_KD, C.FRANKA_FINGER_EFFORT)] * 2
    lower, upper = (*ARM_LOWER, *FINGER_RANGE[:1] * 2), (*ARM_UPPER, *FINGER_RANGE[1:] * 2)
    for joint, (kp, kd, effort), lo, hi in zip(joints, gains, lower, upper, strict=True):
        act = spec.add_actuator(
            default=cls["panda"], name=f"act_{joint}", target=joint, trntype=mujoco.mjtTrn.mjTRN_JOINT
        )
        act.set_to_position(kp=kp, kv=kd)
        act.ctrlrange = [lo, hi]
        act.ctrllimited = True
        act.forcerange = [-effort, effort]
        act.forcelimited = True


def add_franka(spec: mujoco.MjSpec) -> RobotDescription:
    """Add the Panda (base at (1, 0, 0), facing -x) with a wrist camera to ``spec``; describe it for the
    tasks."""
    cls = _defaults(spec)
    link7 = _add_arm(spec, cls)
    _add_hand(spec, link7, cls)
    joints = tuple(f"panda_joint{i}" for i in range(1, 8)) + ("panda_finger_joint1", "panda_finger_joint2")
    _add_actuators(spec, cls, joints)
    spec.add_exclude(bodyname1="world", bodyname2="panda_link0")  # the base stands on the floor
    return RobotDescription(
        name="franka",
        joint_names=joints,
        actuator_names=tuple(f"act_{j}" for j in joints),
        default_qpos=DEFAULT_QPOS,
        lower=(*ARM_LOWER, FINGER_RANGE[0], FINGER_RANGE[0]),
        upper=(*ARM_UPPER, FINGER_RANGE[1], FINGER_RANGE[1]),
        speed_scale=SPEED_SCALE,
        camera=CAMERA_NAME,
        fingertip_sites=("left_grasp", "right_grasp"),
        arm_link_bodies=tuple(f"panda_link{i}" for i in range(8)),
    )
