"""KUKA LBR iiwa 7 (R800) arm with a right Allegro hand, written for this project with ``mujoco.MjSpec``.

Kinematics (joint origins, axes), limits, link masses and centres of mass follow the public numbers of
PixMC's ``kuka_allegro.urdf``; body and joint names keep the URDF names, so code reads like the spec. Geometry
is ours: a capsule, cylinder or box per link (no meshes), sized like the real arm and hand, so contact shapes
and the wrist-camera picture are approximate. FK matches the checkpoints of docs/pixmc_spec.md §8 (mount, index
and thumb points to 1 mm); the three fingertips land on the reference wrist images' tips to 0.5 px horizontally.

Choices where Isaac Gym has no direct MuJoCo equivalent (the tests check the consequences):

* **Scale 0.9** (PixMC's ``set_actor_scale``): joint origins, centres of mass and geom sizes are multiplied by
  ``SCALE``; masses by ``SCALE**3`` and inertias by ``SCALE**5`` (uniform density; whether Isaac Gym scales
  mass is unknown). The fingertip offsets (docs/pixmc_spec.md §1.7) are not scaled: PixMC adds them to the scaled
  poses.
* **Inertia**: the URDF's diagonal entries only; its products of inertia are dropped because several Allegro
  tensors are not positive definite.
* **Gravity-free links** (``disable_gravity=True``): ``gravcomp=1`` on every robot body.
* **PD drives**: a ``position`` actuator per joint with kp = PhysX stiffness, kv = PhysX damping and
  ``forcerange`` = PhysX effort. Like PhysX, the clamp applies to ``kp*e - kv*qdot`` together (joint
  ``damping`` would sit outside the clamp and cap the 0.7 Nm fingers at 0.05 rad/s). The scene's
  ``implicitfast`` integrator makes kv implicit; joint armature (``KUKA_*_ARMATURE`` in constants.py, PhysX
  used none) keeps the effort-clamped low-inertia joints from chattering at dt = 1/240 s.
* **URDF joint friction/damping** are ignored (PixMC overrides damping with the drive value; the friction
  values and why they are left out are in constants.py).
* **Grasp site** ``palm_grasp`` in ``allegro_mount``: the point in front of the palm where the fingers and the
  opposed thumb meet (a site only: no physics); the scripted controller puts objects there.
* **Self-collision**: off by default (KukaReach's collision filter 1); ``self_collision=True`` gives filter 0
  (the other Kuka tasks). Palm/proximal-link pairs that overlap by construction are excluded, and so is the
  thumb's second link against the palm and the mount, which our boxes make fuller than the real palm:
  otherwise the thumb cannot swing into opposition (see ``_EXCLUDED_PAIRS``).
* **Wrist camera** in ``allegro_mount``: the orientation of docs/pixmc_spec.md §1.6, the Franka's fovy (square
  pixels). Its offset (0.05, 0, 0.02) is *not* scaled: a camera is not part of the scaled actor in Isaac Gym, and
  the reference fingertip rows fit better unscaled (mean tip row 92.3 unscaled, 94.7 scaled, reference 93.1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import partial

import mujoco

from ttt_mc.envs import constants as C
from ttt_mc.envs.assets.spec_utils import ROBOT_CONAFFINITY, ROBOT_CONTYPE, add_default, rpy_to_quat
from ttt_mc.envs.robot import RobotDescription

SCALE = 0.9
CAMERA_NAME = "kuka_wrist"
CAMERA_POS = (0.05, 0.0, 0.02)  # allegro_mount frame, metres, not scaled (see module docstring)
CAMERA_XYAXES = (0.0, -1.0, 0.0, -1.0, 0.0, 0.0)
GRASP_SITE = "palm_grasp"
GRASP_SITE_POS = (0.09, 0.0, 0.155)  # allegro_mount frame, metres: fingers' and opposed thumb's meeting point

ARM_JOINTS = tuple(f"iiwa7_joint_{i}" for i in range(1, 8))
FINGERS = ("index", "middle", "ring", "thumb")
HAND_JOINTS = tuple(f"{finger}_joint_{i}" for finger in FINGERS for i in range(4))
JOINT_NAMES = ARM_JOINTS + HAND_JOINTS
ARM_LINK_BODIES = ("iiwa7_base_link", *(f"iiwa7_link_{i}" for i in range(8)), "iiwa7_link_ee")
FINGERTIP_SITES = tuple(f"{finger}_tip" for finger in FINGERS)
# docs/pixmc_spec.md §1.7: fingertip points in each *_link_3 frame, metres after scaling (so not scaled here).
FINGERTIP_OFFSETS = {
    "index": (0.045, 0.01, 0.0),
    "middle": (0.045, 0.01, 0.0),
    "ring": (0.045, 0.01, 0.0),
    "thumb": (0.06, 0.01, 0.0),
}
DEFAULT_QPOS = (0.0, -0.4, 0.0, -1.0, 0.0, 1.0, 0.0) + (0.0,) * 16

# docs/pixmc_spec.md §1.3 drive table and joint limits.
ARM_KP, ARM_KD = 400.0, 80.0
ARM_EFFORT = (320.0, 320.0, 176.0, 176.0, 110.0, 40.0, 40.0)
ARM_LIMIT = (2.967, 2.094, 2.967, 2.094, 2.967, 2.094, 3.054)  # symmetric: [-limit, limit]
HAND_EFFORT = 0.7
FINGER_KP, FINGER_KD = (600.0, 600.0, 600.0, 1000.0), (15.0, 20.0, 15.0, 15.0)
FINGER_RANGE = ((-0.558, 0.558), (-0.279, 1.728), (-0.279, 1.728), (-0.279, 1.728))
THUMB_KP, THUMB_KD = (1000.0, 1000.0, 1000.0, 600.0), (30.0, 20.0, 20.0, 15.0)
THUMB_RANGE = ((0.279, 1.571), (-0.332, 1.152), (-0.279, 1.728), (-0.279, 1.763))

ARM_RGBA = (1.0, 0.423, 0.039, 1.0)  # URDF materials: orange links, grey base and flange
ARM_DARK_RGBA = (0.4, 0.4, 0.4, 1.0)
# The URDF's hand grey is 0.2; under our scene lights 0.55 gives the reference images' brightness (mean hand
# pixel 49 vs 48 in kuka_ego_1.png). The green fingertips keep the URDF colour (57 vs 61).
HAND_RGBA = (0.55, 0.55, 0.55, 1.0)
TIP_RGBA = (0.0, 0.5, 0.0, 1.0)

HALF_PI, PI = 1.57079632679, 3.14159265359  # the URDF's rounding


@dataclass(frozen=True)
class Drive:
    """One DOF's joint range (rad) and PhysX drive: stiffness, damping, effort; plus our armature."""

    lower: float
    upper: float
    kp: float
    kd: float
    effort: float
    armature: float


@dataclass(frozen=True)
class Shape:
    """A primitive geom in URDF units (scaled at build time): capsule/cylinder by ``fromto``, box by
    ``pos`` + half sizes. ``cls`` is the geom class (colour)."""

    kind: str
    size: tuple[float, ...]
    fromto: tuple[float, ...] = ()
    pos: tuple[float, ...] = (0.0, 0.0, 0.0)
    cls: str = "kuka_arm"


@dataclass(frozen=True)
class Link:
    """One body: its origin in the parent (URDF xyz, rpy), an optional hinge about z, inertial, shapes."""

    name: str
    parent: str
    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    drive: Drive | None = None
    mass: float = 0.0
    com: tuple[float, float, float] = (0.0, 0.0, 0.0)
    inertia: tuple[float, float, float] = (0.0, 0.0, 0.0)
    shapes: tuple[Shape, ...] = ()

    @property
    def joint(self) -> str:
        return self.name.replace("_link_", "_joint_")


def _capsule(radius: float, start: tuple[float, ...], end: tuple[float, ...], cls: str = "kuka_arm") -> Shape:
    return Shape("capsule", (radius,), fromto=(*start, *end), cls=cls)


def _cylinder(radius: float, start: tuple[float, ...], end: tuple[float, ...], cls: str) -> Shape:
    return Shape("cylinder", (radius,), fromto=(*start, *end), cls=cls)


def _arm_drive(i: int) -> Drive:
    return Drive(-ARM_LIMIT[i], ARM_LIMIT[i], ARM_KP, ARM_KD, ARM_EFFORT[i], C.KUKA_ARM_ARMATURE)


def _arm_links() -> list[Link]:
    """iiwa7 base, link_0..7 (joint_i moves link_i), link_ee and the Allegro mount; URDF numbers, unscaled."""
    big, small = 0.065, 0.055
    return [
        Link("iiwa7_base_link", "", (0, 0, 0)),
        Link(
            "iiwa7_link_0",
            "iiwa7_base_link",
            (0, 0, 0),
            mass=5.0,
            com=(-0.1, 0, 0.07),
            inertia=(0.05, 0.06, 0.03),
            shapes=(_cylinder(0.085, (0, 0, 0), (0, 0, 0.15), "kuka_arm_dark"),),
        ),
        Link(
            "iiwa7_link_1",
            "iiwa7_link_0",
            (0, 0, 0.15),
            drive=_arm_drive(0),
            mass=3.4525,
            com=(0, -0.03, 0.12),
            inertia=(0.02183, 0.007703, 0.02083),
            shapes=(_capsule(big, (0, 0, 0.04), (0, 0, 0.19)),),
        ),
        Link(
            "iiwa7_link_2",
            "iiwa7_link_1",
            (0, 0, 0.19),
            (HALF_PI, 0, PI),
            _arm_drive(1),
            3.4821,
            (0.0003, 0.059, 0.042),
            (0.02076, 0.02179, 0.00779),
            (_capsule(big, (0, 0, 0), (0, 0.17, 0)),),
        ),
        Link(
            "iiwa7_link_3",
            "iiwa7_link_2",
            (0, 0.21, 0),
            (HALF_PI, 0, PI),
            _arm_drive(2),
            4.05623,
            (0, 0.03, 0.13),
            (0.03204, 0.00972, 0.03042),
            (_capsule(big, (0, 0, 0.04), (0, 0, 0.19)),),
        ),
        Link(
            "iiwa7_link_4",
            "iiwa7_link_3",
            (0, 0, 0.19),
            (HALF_PI, 0, 0),
            _arm_drive(3),
            3.4822,
            (0, 0.067, 0.034),
            (0.02178, 0.02075, 0.007785),
            (_capsule(big, (0, 0, 0), (0, 0.17, 0)),),
        ),
        Link(
            "iiwa7_link_5",
            "iiwa7_link_4",
            (0, 0.21, 0),
            (-HALF_PI, PI, 0),
            _arm_drive(4),
            2.1633,
            (0.0001, 0.021, 0.076),
            (0.01287, 0.005708, 0.01112),
            (_capsule(small, (0, 0, 0.04), (0, 0.03, 0.17)),),
        ),
        Link(
            "iiwa7_link_6",
            "iiwa7_link_5",
            (0, 0.0607, 0.19),
            (HALF_PI, 0, 0),
            _arm_drive(5),
            2.3466,
            (0, 0.0006, 0.0004),
            (0.006509, 0.006259, 0.004527),
            (_capsule(small, (0, 0, 0), (0, 0.04, 0)),),
        ),
        Link(
            "iiwa7_link_7",
            "iiwa7_link_6",
            (0, 0.081, 0.0607),
            (-HALF_PI, PI, 0),
            _arm_drive(6),
            3.129,
            (0, 0, 0.02),
            (0.01464, 0.01465, 0.002872),
            (_cylinder(0.045, (0, 0, 0), (0, 0, 0.071), "kuka_arm_dark"),),
        ),
        Link("iiwa7_link_ee", "iiwa7_link_7", (0, 0, 0.071), mass=0.1, inertia=(1e-3, 1e-3, 1e-3)),
        Link(
            "allegro_mount",
            "iiwa7_link_ee",
            (0, 0, 0),
            mass=0.05,
            inertia=(1e-4, 1e-4, 1e-4),
            shapes=(_cylinder(0.035, (0, 0, 0), (0, 0, 0.03), "kuka_hand"),),
        ),
    ]


# Index/middle/ring links 0..3 (URDF, unscaled): origin in the parent, (mass, com, diagonal inertia), shape.
# The links extend along local +x; flexion (+q) bends them towards the camera side of the palm.
_FINGER_BASES = {
    "index": ((0.0514302, -0.03632, -0.0113), (3.1415, -1.57075, -0.0872638888889)),
    "middle": ((0.0537375, 0.0087771, -0.0113), (3.1415, -1.57075, 0.0)),
    "ring": ((0.0514302, 0.0538749, -0.0113), (3.1415, -1.57075, 0.0872638888889)),
}
_FINGER_ORIGINS = (
    ((0, 0, 0), (3.1415, -1.57075, 1.57075)),
    ((0.054, 0, 0), (0, 0, 0)),
    ((0.0384, 0, 0), (0, 0, 0)),
)
_FINGER_INERTIALS = (
    (0.005, (0, 0, 0), (5.1458e-05, 5.1458e-05, 6.125e-05)),
    (0.125164, (0.027, 0, 0), (6.39979e-06, 8.88687e-05, 9.13751e-05)),
    (0.131691, (0.039, 0, 0), (7.04217e-05, 3.95744e-05, 6.61125e-05)),
    (0.0211922, (0.029, 0, 0), (2.93743e-05, 7.21391e-05, 7.59731e-05)),
)
_FINGER_R, _TIP_R = 0.0115, 0.013
_FINGER_SHAPES = (
    Shape("box", (0.008, 0.012, 0.012), cls="kuka_hand"),
    _capsule(_FINGER_R, (0.004, 0, 0), (0.05, 0, 0), "kuka_hand"),
    _capsule(_FINGER_R, (0.004, 0, 0), (0.034, 0, 0), "kuka_hand"),
    _capsule(_TIP_R, (0.006, 0.002, 0), (0.036, 0.004, 0), "kuka_fingertip"),
)
# Thumb links 0..3: rotation base, proximal (+z), medial and distal (+x); the URDF gives every link 0.1 kg.
_THUMB_ORIGINS = (
    ((-0.0367482, -0.0081281, -0.0295), (-1.57075, -1.57075, 1.48348611111)),
    ((0.005, 0, 0), (1.57075, 0, 0)),
    ((0, 0, 0.0554), (3.1415, -1.57075, 0)),
    ((0.0514, 0, 0), (0, 0, 0)),
)
_THUMB_INERTIAL = (0.1, (0, 0, 0), (5.1458e-5, 5.1458e-5, 6.125e-5))
_THUMB_SHAPES = (
    Shape("box", (0.012, 0.012, 0.012), cls="kuka_hand"),
    _capsule(_FINGER_R, (0, 0, 0.006), (0, 0, 0.05), "kuka_hand"),
    _capsule(_FINGER_R, (0.004, 0, 0), (0.047, 0, 0), "kuka_hand"),
    _capsule(_TIP_R, (0.006, 0.002, 0), (0.05, 0.004, 0), "kuka_fingertip"),
)
# Palm: Allegro palm box (0.095 long, 0.113 wide, 0.041 thick); fingers leave it along palm +x.
_PALM = Link(
    "palm_link",
    "allegro_mount",
    (0.008219, -0.02063, 0.08086),
    (0, -1.5708, 3.14159),
    mass=0.4154,
    inertia=(1e-4, 1e-4, 1e-4),
    shapes=(Shape("box", (0.0475, 0.0565, 0.0204), pos=(0.0055, 0.009, -0.0206), cls="kuka_hand"),),
)


# Pairs MuJoCo's parent/child filter misses (it ignores parents welded to the world): link_1 on the static
# link_0, and the proximal links, which start inside the palm box (the thumb's also touches the mount behind
# it). The thumb's second link grazes the palm box and the mount cylinder (by 1-3 mm) while thumb_joint_0
# swings it into opposition: our boxes are fuller than the real palm, which the thumb passes under, and without
# the exclusion the 0.7 Nm drive stalls at thumb_joint_0 ~ 0.4 and the hand cannot close on anything.
# The base on the floor needs nothing: MuJoCo never collides two static bodies.
_EXCLUDED_PAIRS = (
    ("iiwa7_link_0", "iiwa7_link_1"),
    *((_PALM.name, f"{finger}_link_1") for finger in FINGERS),
    ("allegro_mount", "thumb_link_1"),
    (_PALM.name, "thumb_link_2"),
    ("allegro_mount", "thumb_link_2"),
)


def _digit_links(finger: str) -> list[Link]:
    """The four links of one finger (or the thumb), each moved by ``<finger>_joint_<i>``."""
    if finger == "thumb":
        origins, inertials, shapes = _THUMB_ORIGINS, (_THUMB_INERTIAL,) * 4, _THUMB_SHAPES
        kp, kd, ranges = THUMB_KP, THUMB_KD, THUMB_RANGE
    else:
        origins, inertials, shapes = (
            (_FINGER_BASES[finger], *_FINGER_ORIGINS),
            _FINGER_INERTIALS,
            _FINGER_SHAPES,
        )
        kp, kd, ranges = FINGER_KP, FINGER_KD, FINGER_RANGE
    links, parent = [], _PALM.name
    for i in range(4):
        drive = Drive(*ranges[i], kp[i], kd[i], HAND_EFFORT, C.KUKA_HAND_ARMATURE)
        mass, com, inertia = inertials[i]
        links.append(Link(f"{finger}_link_{i}", parent, *origins[i], drive, mass, com, inertia, (shapes[i],)))
        parent = links[-1].name
    return links


def kuka_links() -> list[Link]:
    """All links in depth-first order, so MuJoCo's DOF order is PixMC's (arm 1..7, index, middle, ring,
    thumb)."""
    return [*_arm_links(), _PALM, *(link for finger in FINGERS for link in _digit_links(finger))]


def _scaled(values: tuple[float, ...]) -> list[float]:
    return [SCALE * v for v in values]


def _geom_classes(spec: mujoco.MjSpec, self_collision: bool) -> dict[str, mujoco.MjsDefault]:
    """Named geom classes ('kuka' and one per colour). Robot geoms use the shared robot collision bits, plus
    their own type bit in their affinity when they should collide with each other."""
    root = add_default(spec, "kuka")
    root.geom.contype = ROBOT_CONTYPE
    root.geom.conaffinity = ROBOT_CONAFFINITY | (ROBOT_CONTYPE if self_collision else 0)
    root.geom.friction = list(C.FRICTION)
    root.geom.density = 0.0  # mass and inertia come from the explicit link inertials
    classes = {}
    for name, rgba in (
        ("kuka_arm", ARM_RGBA),
        ("kuka_arm_dark", ARM_DARK_RGBA),
        ("kuka_hand", HAND_RGBA),
        ("kuka_fingertip", TIP_RGBA),
    ):
        classes[name] = add_default(spec, name, root)
        classes[name].geom.rgba = list(rgba)
    return classes


_GEOM_TYPES = {
    "capsule": mujoco.mjtGeom.mjGEOM_CAPSULE,
    "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER,
    "box": mujoco.mjtGeom.mjGEOM_BOX,
}


def _add_link(
    spec: mujoco.MjSpec, parent: mujoco.MjsBody, link: Link, classes: dict[str, mujoco.MjsDefault]
) -> mujoco.MjsBody:
    """One scaled, gravity-compensated body with its inertial, shapes, and (if driven) hinge + PD actuator.

    Joint ranges follow the spec's angle unit (a bare MjSpec compiles in degrees); control ranges are radians
    (MuJoCo never converts them)."""
    body = parent.add_body(name=link.name, pos=_scaled(link.xyz), quat=rpy_to_quat(*link.rpy), gravcomp=1.0)
    if link.mass > 0:
        body.explicitinertial = True
        body.mass = link.mass * SCALE**3
        body.ipos = _scaled(link.com)
        body.inertia = [v * SCALE**5 for v in link.inertia]
    for shape in link.shapes:
        place = {"fromto": _scaled(shape.fromto)} if shape.fromto else {"pos": _scaled(shape.pos)}
        size = [*_scaled(shape.size), *[0.0] * (3 - len(shape.size))]
        body.add_geom(default=classes[shape.cls], type=_GEOM_TYPES[shape.kind], size=size, **place)
    drive = link.drive
    if drive is not None:
        unit = 180.0 / math.pi if spec.compiler.degree else 1.0
        body.add_joint(
            name=link.joint,
            type=mujoco.mjtJoint.mjJNT_HINGE,
            axis=[0, 0, 1],
            range=[drive.lower * unit, drive.upper * unit],
            armature=drive.armature,
        )
        act = spec.add_actuator(name=f"act_{link.joint}", target=link.joint, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.set_to_position(kp=drive.kp, kv=drive.kd)
        act.ctrlrange = [drive.lower, drive.upper]
        act.ctrllimited = True
        act.forcerange = [-drive.effort, drive.effort]
        act.forcelimited = True
    return body


def _add_sites_and_camera(spec: mujoco.MjSpec) -> None:
    for finger, site in zip(FINGERS, FINGERTIP_SITES, strict=True):
        spec.body(f"{finger}_link_3").add_site(
            name=site, pos=list(FINGERTIP_OFFSETS[finger]), size=[0.005, 0, 0], group=4
        )
    spec.body("allegro_mount").add_site(name=GRASP_SITE, pos=list(GRASP_SITE_POS), size=[0.005, 0, 0], group=4)
    camera = spec.body("allegro_mount").add_camera(name=CAMERA_NAME, pos=list(CAMERA_POS), fovy=C.FRANKA_CAMERA_FOVY)
    camera.alt.type = mujoco.mjtOrientation.mjORIENTATION_XYAXES
    camera.alt.xyaxes = list(CAMERA_XYAXES)


def add_kuka(spec: mujoco.MjSpec, self_collision: bool = False) -> RobotDescription:
    """Add the 0.9-scaled iiwa7 + Allegro (base at ``C.ROBOT_BASE_POS``, facing -x) to ``spec``; describe it.

    The scene must integrate with ``implicitfast`` (``scene.new_scene`` does) for the drives to be stable.
    """
    if spec.body("iiwa7_base_link") is not None:
        raise ValueError("add_kuka: this spec already has a Kuka (body 'iiwa7_base_link'); add one robot per scene")
    classes = _geom_classes(spec, self_collision)
    bodies = {"": spec.worldbody}
    for link in kuka_links():
        bodies[link.name] = _add_link(spec, bodies[link.parent], link, classes)
    bodies["iiwa7_base_link"].pos = list(C.ROBOT_BASE_POS)
    bodies["iiwa7_base_link"].quat = list(C.ROBOT_BASE_QUAT)
    _add_sites_and_camera(spec)
    for body1, body2 in _EXCLUDED_PAIRS:
        spec.add_exclude(bodyname1=body1, bodyname2=body2)
    drives = {link.joint: link.drive for link in kuka_links() if link.drive is not None}
    return RobotDescription(
        name="kuka",
        joint_names=JOINT_NAMES,
        actuator_names=tuple(f"act_{j}" for j in JOINT_NAMES),
        default_qpos=DEFAULT_QPOS,
        lower=tuple(drives[j].lower for j in JOINT_NAMES),
        upper=tuple(drives[j].upper for j in JOINT_NAMES),
        speed_scale=(1.0,) * len(JOINT_NAMES),
        camera=CAMERA_NAME,
        fingertip_sites=FINGERTIP_SITES,
        arm_link_bodies=ARM_LINK_BODIES,
    )


add_kuka_self_colliding = partial(add_kuka, self_collision=True)
