"""Graspable objects for the Pick/Move tasks: the training cube, test-time object swaps and distractors.

Everything is built from primitives (no meshes), with realistic sizes and masses. Each object is a free
body whose origin is the centre of its bounding box, so "object position" means the same thing for every
shape and a resting object's origin sits ``half_height`` above the table.

The builders are robot-agnostic: the cube edge is a parameter (0.045 m Franka, 0.06 m Kuka), and the
distractors are sized relative to it.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from ttt_mc.envs import constants as C
from ttt_mc.envs.assets.spec_utils import ENV_CONAFFINITY, ENV_CONTYPE

# --- Physical constants PixMC leaves at Isaac Gym defaults [unknown in the spec; chosen here] ---
CUBE_RGBA = (0.0, 0.447, 0.741, 1.0)  # PixMC's cube colour
FRANKA_CUBE_EDGE = 0.045
KUKA_CUBE_EDGE = 0.06

# --- Test-time objects (sizes/masses of the YCB items they stand in for) ---
BOX_HALF = (0.03, 0.079, 0.105)  # cracker box, standing upright, thin side facing the robot
BOX_MASS = 0.411
CAN_RADIUS, CAN_HALF_HEIGHT, CAN_MASS = 0.033, 0.05, 0.349  # soup can, 6.6 cm x 10 cm
MUG_RADIUS, MUG_HALF_HEIGHT, MUG_MASS = 0.037, 0.045, 0.118
MUG_HANDLE_REACH, MUG_HANDLE_THICK = 0.03, 0.008
BANANA_RADIUS, BANANA_ARC_RADIUS, BANANA_ARC_ANGLE, BANANA_SEGMENTS, BANANA_MASS = 0.018, 0.12, 1.5, 5, 0.066
DISTRACTOR_SIZE_SCALE = 4.0 / 3.0  # "size" distractor edge: 6 cm next to the Franka cube
DISTRACTOR_GREEN = (0.13, 0.62, 0.24, 1.0)

OBJECT_KINDS = ("cube", "box", "can", "mug", "banana")
DISTRACTOR_KINDS = ("color", "shape", "size")


@dataclass(frozen=True)
class ObjectShape:
    """A free object: how to add its geoms to a body, and the footprint used for placement."""

    kind: str
    half_height: float  # resting origin height above the supporting surface
    radius: float  # radius of a vertical cylinder that contains the object (for non-overlap sampling)
    add_geoms: Callable[[mujoco.MjsBody, str], None]


def _physics(geom: mujoco.MjsGeom, mass: float | None = None) -> mujoco.MjsGeom:
    """Apply the shared contact settings; give the geom an explicit mass, or the shared density."""
    geom.contype, geom.conaffinity = ENV_CONTYPE, ENV_CONAFFINITY
    geom.friction = C.OBJECT_FRICTION
    geom.condim = C.OBJECT_CONDIM
    if mass is None:
        geom.density = C.OBJECT_DENSITY
    else:
        geom.mass = mass
    return geom


def _decoration(body: mujoco.MjsBody, name: str, **kw) -> None:
    """A visual-only geom (no contacts, no mass), e.g. a label band or a lid."""
    body.add_geom(name=name, contype=0, conaffinity=0, density=0.0, **kw)


def _cube_geoms(edge: float, rgba: Sequence[float]) -> Callable[[mujoco.MjsBody, str], None]:
    def add(body: mujoco.MjsBody, name: str) -> None:
        h = edge / 2
        _physics(body.add_geom(name=f"{name}_cube", type=mujoco.mjtGeom.mjGEOM_BOX, size=(h, h, h), rgba=rgba))

    return add


def _sphere_geoms(radius: float, rgba: Sequence[float]) -> Callable[[mujoco.MjsBody, str], None]:
    def add(body: mujoco.MjsBody, name: str) -> None:
        geom = body.add_geom(name=f"{name}_sphere", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=(radius, 0, 0), rgba=rgba)
        _physics(geom)

    return add


def _add_box(body: mujoco.MjsBody, name: str) -> None:
    """Cracker-box-like cuboid: red box with a lighter label panel on the side facing the robot."""
    geom = body.add_geom(name=f"{name}_box", type=mujoco.mjtGeom.mjGEOM_BOX, size=BOX_HALF, rgba=(0.78, 0.12, 0.1, 1))
    _physics(geom, BOX_MASS)
    hx, hy, hz = BOX_HALF
    label = {
        "type": mujoco.mjtGeom.mjGEOM_BOX,
        "size": (0.001, hy * 0.7, hz * 0.4),
        "rgba": (0.95, 0.85, 0.3, 1),
    }
    _decoration(body, f"{name}_box_label", pos=(hx, 0, hz * 0.2), **label)


def _add_can(body: mujoco.MjsBody, name: str) -> None:
    """Soup-can-like cylinder with a grey lid."""
    size = (CAN_RADIUS, CAN_HALF_HEIGHT, 0)
    _physics(
        body.add_geom(name=f"{name}_can", type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=size, rgba=(0.75, 0.1, 0.12, 1)),
        CAN_MASS,
    )
    lid = {
        "type": mujoco.mjtGeom.mjGEOM_CYLINDER,
        "size": (CAN_RADIUS * 0.97, 0.002, 0),
        "rgba": (0.7, 0.7, 0.72, 1),
    }
    _decoration(body, f"{name}_can_lid", pos=(0, 0, CAN_HALF_HEIGHT), **lid)


def _add_mug(body: mujoco.MjsBody, name: str) -> None:
    """Mug: a solid cylinder (dark disc on top for the opening) and a C-shaped handle of three boxes on +y."""
    rgba = (0.85, 0.2, 0.15, 1)
    cyl = body.add_geom(
        name=f"{name}_mug",
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        size=(MUG_RADIUS, MUG_HALF_HEIGHT, 0),
        rgba=rgba,
    )
    _physics(cyl, MUG_MASS * 0.85)
    t, reach = MUG_HANDLE_THICK / 2, MUG_HANDLE_REACH
    arm_y = MUG_RADIUS + reach / 2
    parts = (
        ("handle_top", (0, arm_y, MUG_HALF_HEIGHT * 0.6), (t, reach / 2, t)),
        ("handle_bottom", (0, arm_y, -MUG_HALF_HEIGHT * 0.6), (t, reach / 2, t)),
        ("handle_grip", (0, MUG_RADIUS + reach - t, 0), (t, t, MUG_HALF_HEIGHT * 0.6 + t)),
    )
    for part, pos, half in parts:
        geom = body.add_geom(name=f"{name}_mug_{part}", type=mujoco.mjtGeom.mjGEOM_BOX, pos=pos, size=half, rgba=rgba)
        _physics(geom, MUG_MASS * 0.05)
    opening = {
        "type": mujoco.mjtGeom.mjGEOM_CYLINDER,
        "size": (MUG_RADIUS * 0.85, 0.001, 0),
        "rgba": (0.2, 0.05, 0.04, 1),
    }
    _decoration(body, f"{name}_mug_opening", pos=(0, 0, MUG_HALF_HEIGHT), **opening)


def _banana_points() -> np.ndarray:
    """Capsule joint points along a flat arc, shifted so their bounding box is centred on the origin."""
    angles = np.linspace(-BANANA_ARC_ANGLE / 2, BANANA_ARC_ANGLE / 2, BANANA_SEGMENTS + 1)
    pts = np.stack([BANANA_ARC_RADIUS * np.cos(angles), BANANA_ARC_RADIUS * np.sin(angles), np.zeros_like(angles)], 1)
    return pts - (pts.min(0) + pts.max(0)) / 2


def _add_banana(body: mujoco.MjsBody, name: str) -> None:
    """Banana lying flat: a chain of capsules along a circular arc, tips darker."""
    pts = _banana_points()
    for i, (a, b) in enumerate(zip(pts[:-1], pts[1:], strict=True)):
        tip = i in (0, BANANA_SEGMENTS - 1)
        geom = body.add_geom(
            name=f"{name}_banana{i}",
            type=mujoco.mjtGeom.mjGEOM_CAPSULE,
            fromto=(*a, *b),
            size=(BANANA_RADIUS * (0.8 if tip else 1.0), 0, 0),
            rgba=(0.55, 0.45, 0.1, 1) if tip else (0.95, 0.82, 0.2, 1),
        )
        _physics(geom, BANANA_MASS / BANANA_SEGMENTS)


def _banana_radius() -> float:
    return float(np.linalg.norm(_banana_points()[:, :2], axis=1).max()) + BANANA_RADIUS


def cube_shape(edge: float, rgba: Sequence[float] = CUBE_RGBA) -> ObjectShape:
    """A cube of edge ``edge`` (the PixMC training object with the default colour)."""
    return ObjectShape("cube", edge / 2, edge / math.sqrt(2), _cube_geoms(edge, rgba))


def target_shape(kind: str | None, cube_edge: float) -> ObjectShape:
    """The object to pick: the training cube (``None`` or ``"cube"``) or a test-time stand-in."""
    if kind is None or kind == "cube":
        return cube_shape(cube_edge)
    shapes = {
        "box": lambda: ObjectShape("box", BOX_HALF[2], math.hypot(*BOX_HALF[:2]), _add_box),
        "can": lambda: ObjectShape("can", CAN_HALF_HEIGHT, CAN_RADIUS, _add_can),
        "mug": lambda: ObjectShape("mug", MUG_HALF_HEIGHT, MUG_RADIUS + MUG_HANDLE_REACH, _add_mug),
        "banana": lambda: ObjectShape("banana", BANANA_RADIUS, _banana_radius(), _add_banana),
    }
    if kind not in shapes:
        raise ValueError(f"unknown object {kind!r}; expected one of {(None, *OBJECT_KINDS)}")
    return shapes[kind]()


def distractor_shape(kind: str, cube_edge: float) -> ObjectShape:
    """A distractor that differs from the training cube in exactly one attribute: colour, shape or size."""
    if kind == "color":
        return cube_shape(cube_edge, DISTRACTOR_GREEN)
    if kind == "shape":
        return ObjectShape("sphere", cube_edge / 2, cube_edge / 2, _sphere_geoms(cube_edge / 2, CUBE_RGBA))
    if kind == "size":
        return cube_shape(cube_edge * DISTRACTOR_SIZE_SCALE)
    raise ValueError(f"unknown distractor {kind!r}; expected one of {(None, *DISTRACTOR_KINDS)}")


def use_grasp_contacts(spec: mujoco.MjSpec) -> None:
    """Scene-wide contact settings under which pinch grasps hold (see constants.GRASP_IMPRATIO)."""
    spec.option.impratio = C.GRASP_IMPRATIO
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC


def add_free_object(spec: mujoco.MjSpec, name: str, shape: ObjectShape, pos: Sequence[float]) -> None:
    """Add ``shape`` as a free top-level body ``name`` (free joint ``<name>_joint``) at ``pos``."""
    body = spec.worldbody.add_body(name=name, pos=pos)
    body.add_freejoint(name=f"{name}_joint")
    shape.add_geoms(body, name)


def sample_separated_xy(
    rng: np.random.Generator,
    center: Sequence[float],
    delta: Sequence[float],
    radii: Sequence[float],
    clearance: float = 0.02,
    max_tries: int = 1000,
) -> np.ndarray:
    """Sample one xy per radius, uniform in ``center +- delta``, with footprints at least ``clearance`` apart.

    Objects are placed in order; each is rejection-sampled against those already placed.
    """
    center, delta = np.asarray(center, float), np.asarray(delta, float)
    placed: list[np.ndarray] = []
    for i, r in enumerate(radii):
        for _ in range(max_tries):
            xy = center + rng.uniform(-delta, delta)
            if all(np.linalg.norm(xy - p) >= r + radii[j] + clearance for j, p in enumerate(placed)):
                placed.append(xy)
                break
        else:
            raise RuntimeError(f"could not place object {i} (radius {r}) without overlap in {max_tries} tries")
    return np.stack(placed)


def free_pose(pos: np.ndarray) -> np.ndarray:
    """Free-joint qpos (..., 7) at positions ``pos`` (..., 3), upright (PixMC's post-#9 reset orientation)."""
    pos = np.asarray(pos, float)
    quat = np.broadcast_to(np.array([1.0, 0.0, 0.0, 0.0]), (*pos.shape[:-1], 4))
    return np.concatenate([pos, quat], axis=-1)


@dataclass(frozen=True)
class GraspPart:
    """Where to grasp a free object, from its collision geoms (body frame; objects rest unrotated, so it is
    also the world frame until the object is touched).

    ``centre`` is the centre of the graspable part relative to the body origin, ``top`` the height of that
    part's top above the origin, ``half_width`` its half extent across the closing direction, and
    ``closing_axes`` the horizontal unit axes along which fingers may close on it.
    """

    centre: np.ndarray
    top: float
    half_width: float
    closing_axes: tuple[tuple[float, float, float], ...]


_X_AXIS, _Y_AXIS = (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)


def grasp_part(model: mujoco.MjModel, body: str) -> GraspPart:
    """The graspable part of ``body``: its colliding geom nearest the body's centre of mass.

    That is the cube, the box, the can, the mug's cylinder (not its handle, which carries little mass) and the
    banana's middle capsule (not its bounding-box centre, which lies off the curved banana). Fingers close
    across a box's thinner side, across a capsule lying flat, and on a cylinder along an axis that keeps them
    clear of the other geoms (a mug closes perpendicular to its handle).
    """
    b = model.body(body)
    geoms = [g for g in range(b.geomadr[0], b.geomadr[0] + b.geomnum[0]) if model.geom_contype[g]]
    if not geoms:
        raise ValueError(f"body {body!r} has no colliding geom to grasp")
    com = model.body_ipos[b.id]
    g = min(geoms, key=lambda k: np.linalg.norm(model.geom_pos[k] - com))
    centre, size, kind = model.geom_pos[g].copy(), model.geom_size[g], mujoco.mjtGeom(int(model.geom_type[g]))
    if kind == mujoco.mjtGeom.mjGEOM_BOX:
        thinner = (_X_AXIS,) if size[0] < size[1] else (_Y_AXIS,)
        axes = (_X_AXIS, _Y_AXIS) if math.isclose(size[0], size[1]) else thinner
        return GraspPart(centre, centre[2] + size[2], float(min(size[0], size[1])), axes)
    if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:  # lying flat: close across its axis
        axis = np.zeros(9)
        mujoco.mju_quat2Mat(axis, model.geom_quat[g])
        along = axis.reshape(3, 3)[:, 2]
        across = np.array([-along[1], along[0], 0.0]) / np.linalg.norm(along[:2])
        return GraspPart(centre, centre[2] + size[0], float(size[0]), (tuple(across),))
    if kind in (mujoco.mjtGeom.mjGEOM_CYLINDER, mujoco.mjtGeom.mjGEOM_SPHERE):
        height = size[1] if kind == mujoco.mjtGeom.mjGEOM_CYLINDER else size[0]
        others = [model.geom_pos[k][:2] - centre[:2] for k in geoms if k != g]
        axes = tuple(
            a for a in (_X_AXIS, _Y_AXIS) if all(abs(np.dot(a[:2], o)) < 0.5 * np.linalg.norm(o) for o in others)
        )
        return GraspPart(centre, centre[2] + height, float(size[0]), axes or (_X_AXIS, _Y_AXIS))
    raise ValueError(f"no grasp rule for a {kind.name} geom (body {body!r})")
