"""Every number the PixMC port uses, in one place.

Values marked "spec" come from docs/pixmc_spec.md (the MVP code's task facts); values marked "ours" are
choices of this port (the spec leaves them to Isaac Gym defaults, or the spec value is unstable in MuJoCo).
"""

from __future__ import annotations

# --- timing -------------------------------------------------------------------------------------------------
CONTROL_DT = 1.0 / 60.0  # spec: env step and the dt used in the action integration
SUBSTEPS = 4  # ours: a single 1/60 s MuJoCo step is unstable; 4 substeps of 1/240 s settle
PHYSICS_DT = CONTROL_DT / SUBSTEPS

# --- action / observation scaling (docs/pixmc_spec.md §1.3, §1.6) -----------------------------------------------------
ACTION_CLIP = 1.0
ACTION_SCALE = 7.5
DOF_VELOCITY_SCALE = 0.1
OBS_CLIP = 5.0
RESET_NOISE = 0.125  # docs/pixmc_spec.md §1.5: q = clamp(q_default + U(-0.125, 0.125), lower, upper)

# --- success bookkeeping (docs/pixmc_spec.md §1.9) --------------------------------------------------------------------
SUCCESS_HOLD_STEPS = 10

# --- Franka drive (docs/pixmc_spec.md §1.3 table; finger gains are ours) ----------------------------------------------
FRANKA_ARM_KP = 400.0  # spec
FRANKA_ARM_KD = 80.0  # spec
FRANKA_ARM_EFFORT = (87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0)  # spec (URDF)
# ours: the spec's 1e6 N/m finger stiffness is far beyond what explicit stiffness at 1/240 s tolerates for a
# 15 g finger; 2000 N/m with finger armature 0.1 kg and kd 100 (implicit damping) is stable and reaches a 1 cm
# target in ~3 control steps, with the spec's 200 N force limit.
FRANKA_FINGER_KP = 2000.0
FRANKA_FINGER_KD = 100.0
FRANKA_FINGER_EFFORT = 200.0  # spec (override of the URDF's 20 N)
FRANKA_FINGER_ARMATURE = 0.1  # ours
FRANKA_ARM_ARMATURE = 0.01  # ours (small, keeps the PD well conditioned)

# --- contact and friction (ours: Isaac Gym defaults are unknown) --------------------------------------------
FRICTION = (1.0, 0.005, 0.0001)  # MuJoCo default sliding/torsional/rolling
PAD_FRICTION = (1.5, 0.01, 0.0001)  # rubber finger pads grip a little better
ARM_CONTACT_TERMINATES = True  # docs/pixmc_spec.md §1.8 (any arm-link contact here; the spec uses net force > 1 N)
OBJECT_DENSITY = 1000.0  # kg/m^3: Isaac Gym's AssetOptions default density -> 4.5 cm cube = 0.091 kg
OBJECT_FRICTION = FRICTION  # sliding (Isaac Gym default 1.0), torsional, rolling
OBJECT_CONDIM = 4  # torsional friction, so a cube pinched by two fingertips does not spin freely
# ours: with MuJoCo's pyramidal cones and impratio 1 a pulled handle or lifted cube creeps out of a pinch grasp;
# elliptic cones with impratio 10 (set by the Pick/Move/Cabinet scenes) make such grasps hold.
GRASP_IMPRATIO = 10.0
DRAWER_DENSITY = 500.0  # wood-like; the drawer slides horizontally, so only its inertia matters

# --- Kuka drive (docs/pixmc_spec.md §1.3 table; armatures are ours) ---------------------------------------------
# Known from PixMC's kuka_*.py and kuka_allegro.urdf (the gains and efforts live in assets/kuka.py):
#   every Allegro joint: effort 0.7 Nm (the task's override of the URDF's 0.35), stiffness 600/600/600/1000
#   (index, middle, ring joints 0..3) and 1000/1000/1000/600 (thumb), damping 15/20/15/15 and 30/20/20/15;
#   velocity limit 6.283 rad/s. Contact friction: Isaac Gym's default 1.0 (the URDF's <gazebo> mu 0.2 tags are
#   Gazebo-only), which FRICTION matches. PhysX ran TGS with 12 position / 1 velocity iterations at one 1/60 s
#   step, contact offset 5 mm (scripted grasps here rely on MuJoCo settings instead: GRASP_IMPRATIO).
# URDF joint friction (Coulomb, Nm), not applied: index/middle/ring 0.052, 0.015, 0.006, 0.023 (joints 0..3),
#   thumb 0.035, arm 0.025. Whether Isaac Gym's PhysX honours it is unknown; it is under 8 % of the 0.7 Nm
#   effort, the scripted grasps do not need it, and as MuJoCo frictionloss it costs ~20 % of Kuka sim speed.
KUKA_ARM_ARMATURE = 0.05  # kg m^2; below ~0.01 the 40 Nm wrist drives chatter at their clamp
# kg m^2; trades chatter at the 0.7 Nm clamp against tracking lag. Of the order of the URDF's identified
# Allegro rotor inertias (0.0035-0.0043, index finger), which PixMC does not load (they are a comment there).
KUKA_HAND_ARMATURE = 0.003

# --- Kuka scripted grasp (ours: how the scripted controller uses the Allegro hand, scripted.hands.AllegroGrasp)
KUKA_GRASP_TILT = 0.45  # rad the palm is pitched from level: a level palm cannot reach x > 0.45 at table height
KUKA_OPEN_FINGER = (0.0, 0.0, 0.0, 0.0)  # index/middle/ring joints 0..3 while approaching (straight)
KUKA_OPEN_THUMB = (1.5, 0.0, 0.0, 0.3)  # thumb rotated into opposition, not flexed
# Thumb target past any object: it presses at its 0.7 Nm limit. Its tip joint stays straight so the tip sweeps
# through the pinch point (a flexed tip curls over a can and slips off it).
KUKA_SQUEEZE_THUMB = (1.5, 0.0, 1.3, 0.0)
KUKA_DISTAL_RATIO = 0.3  # finger joints 2 and 3 flex this fraction of joint 1 (a slightly curled finger)
KUKA_FINGER_WALL_GAP = 0.005  # m short of the object's far face: fingers hold there, unsaturated
# A part of a smaller half height is hooked, not walled: the wall's fingertips reach 2.4 cm below the pinch site,
# which for a lower part is under the table. Hooked, the fingers hold KUKA_HOOK_FINGER from the approach on (their
# tips come down behind the part's far side) and the pinch site goes to the part's bottom, KUKA_HOOK_SETBACK beyond
# its centre along the fingers, so that the thumb's arc, near its lowest, meets the part's near side.
KUKA_HOOK_HALF_HEIGHT = 0.025
KUKA_HOOK_FINGER = (0.0, 0.2, 1.3, 0.8)  # index/middle/ring joints 0..3: curled back, the fingertip level
KUKA_HOOK_SETBACK = 0.0425  # m; mid-window: 4 to 4.75 cm grasp the banana in 48 of 48 envs (seeds 0-5)
KUKA_HOOK_OPEN_THUMB = (1.5, 0.0, -0.25, 0.0)  # lifted: 2 cm over the site (at table height), KUKA_OPEN_THUMB 5 mm

# --- rendering (docs/pixmc_spec.md §1.6) ---------------------------------------------------------------------------
FRANKA_CAMERA_FOVY = 104.95  # square pixels, the 224x224 centre crop of a 298x224 hfov-120 sensor
CAMERA_ZNEAR_M = 0.005  # absolute near plane; must be < 1.5 cm so the hand housing shows in the wrist view
CAMERA_ZFAR_M = 20.0
OFFSCREEN_MAX_PX = 512  # offscreen buffer size (largest render, including overview cameras)

# --- world layout (docs/pixmc_spec.md §1.2) ---------------------------------------------------------------------------
ROBOT_BASE_POS = (1.0, 0.0, 0.0)
ROBOT_BASE_QUAT = (0.0, 0.0, 0.0, 1.0)  # 180 deg about z (w, x, y, z)
TABLE_SIZE = (0.6, 1.0, 0.4)
TABLE_CENTER = (0.5, 0.0, 0.2)
GOAL_RADIUS = 0.04
GOAL_RGBA = (0.466, 0.674, 0.188, 1.0)
TABLE_RGBA = (0.95, 0.95, 0.95, 1.0)
GRAVITY = (0.0, 0.0, -9.81)
