"""The PixMC world shared by all tasks: floor, lights, table, goal sphere, and fast CPU render settings.

Layout follows docs/pixmc_spec.md §1.2. Appearance follows the reference images (grey checker floor, black
background, white table, green goal). Render settings are tuned for llvmpipe (docs/pixmc_spec.md §6): no
shadows, no reflections, no MSAA, no skybox -- the reference frames do have shadows, ours do not.
"""

from __future__ import annotations

import mujoco
import numpy as np

from ttt_mc.envs import constants as C
from ttt_mc.envs.assets.spec_utils import ENV_CONAFFINITY, ENV_CONTYPE

FLOOR_SQUARE_M = 0.5  # checker square size: a guess from the reference overview image
FLOOR_RGB1, FLOOR_RGB2 = (0.45, 0.45, 0.45), (0.6, 0.6, 0.6)
# A finite floor with coarse render quads: MuJoCo draws an infinite plane (size 0) or a fine grid spacing
# (size[2]) as thousands of quads, which made llvmpipe 20x slower (13 ms vs 0.5 ms per 112 px frame).
FLOOR_HALF_SIZE_M = 20.0
FLOOR_GRID_M = 2.0
RENDER_SLICES = 16  # capsule/cylinder/sphere tessellation (MuJoCo default 28): fewer triangles


def new_scene(name: str = "pixmc") -> mujoco.MjSpec:
    """An MjSpec holding the physics options, visual settings, floor and lights (no robot yet)."""
    spec = mujoco.MjSpec()
    spec.modelname = name
    spec.compiler.degree = False  # every angle in these builders is in radians (joint ranges, eulers)
    spec.option.timestep = C.PHYSICS_DT
    spec.option.gravity = list(C.GRAVITY)
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    _visual_settings(spec)
    _add_floor(spec)
    _add_lights(spec)
    return spec


def _visual_settings(spec: mujoco.MjSpec) -> None:
    spec.visual.quality.shadowsize = 0
    spec.visual.quality.offsamples = 0
    spec.visual.quality.numslices = RENDER_SLICES
    spec.visual.quality.numstacks = RENDER_SLICES // 2
    spec.visual.global_.offwidth = C.OFFSCREEN_MAX_PX
    spec.visual.global_.offheight = C.OFFSCREEN_MAX_PX
    spec.visual.headlight.ambient = [0.35, 0.35, 0.35]
    spec.visual.headlight.diffuse = [0.45, 0.45, 0.45]
    spec.visual.headlight.specular = [0.0, 0.0, 0.0]


def _add_floor(spec: mujoco.MjSpec) -> None:
    spec.add_texture(
        name="checker",
        type=mujoco.mjtTexture.mjTEXTURE_2D,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
        rgb1=list(FLOOR_RGB1),
        rgb2=list(FLOOR_RGB2),
        width=64,
        height=64,
    )
    mat = spec.add_material(name="floor", texrepeat=[1 / (2 * FLOOR_SQUARE_M)] * 2, texuniform=True, reflectance=0)
    mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "checker"
    spec.worldbody.add_geom(
        name="floor",
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[FLOOR_HALF_SIZE_M, FLOOR_HALF_SIZE_M, FLOOR_GRID_M],
        material="floor",
        contype=ENV_CONTYPE,
        conaffinity=ENV_CONAFFINITY,
    )


def _add_lights(spec: mujoco.MjSpec) -> None:
    spec.worldbody.add_light(
        name="sun",
        type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
        dir=[0.3, 0.2, -1.0],
        castshadow=False,
        diffuse=[0.55, 0.55, 0.55],
        specular=[0.1, 0.1, 0.1],
    )


def add_table(spec: mujoco.MjSpec) -> None:
    """Fixed white box 0.6 x 1.0 x 0.4 m centred at (0.5, 0, 0.2) (docs/pixmc_spec.md §1.2)."""
    spec.worldbody.add_geom(
        name="table",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        pos=list(C.TABLE_CENTER),
        size=[s / 2 for s in C.TABLE_SIZE],
        rgba=list(C.TABLE_RGBA),
        contype=ENV_CONTYPE,
        conaffinity=ENV_CONAFFINITY,
    )


def add_goal(spec: mujoco.MjSpec, pos: tuple[float, float, float], name: str = "goal") -> None:
    """Green visual-only sphere on a mocap body (spec: collides with nothing, ignores gravity)."""
    body = spec.worldbody.add_body(name=name, mocap=True, pos=list(pos))
    body.add_geom(
        name=name,
        type=mujoco.mjtGeom.mjGEOM_SPHERE,
        size=[C.GOAL_RADIUS, 0, 0],
        rgba=list(C.GOAL_RGBA),
        contype=0,
        conaffinity=0,
    )


def compile_scene(spec: mujoco.MjSpec) -> mujoco.MjModel:
    """Compile and apply settings that must be absolute in metres (near plane) after the extent is known."""
    model = spec.compile()
    model.vis.map.znear = C.CAMERA_ZNEAR_M / model.stat.extent
    model.vis.map.zfar = C.CAMERA_ZFAR_M / model.stat.extent
    model.light_castshadow[:] = 0
    model.mat_reflectance[:] = 0
    return model


OVERVIEW_POS = (-0.1, -1.1, 1.25)
OVERVIEW_LOOKAT = (0.65, 0.0, 0.5)


def add_overview_camera(spec: mujoco.MjSpec, name: str = "overview") -> None:
    """A fixed world camera looking at the table and the robot (galleries, debugging)."""
    pos, target = np.asarray(OVERVIEW_POS), np.asarray(OVERVIEW_LOOKAT)
    forward = (target - pos) / np.linalg.norm(target - pos)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    cam = spec.worldbody.add_camera(name=name, pos=list(pos), fovy=55.0)
    cam.alt.type = mujoco.mjtOrientation.mjORIENTATION_XYAXES
    cam.alt.xyaxes = [*right, *up]
