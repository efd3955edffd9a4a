"""The simulated cell's configuration and its MJCF model, built procedurally.

World layout (metres, world z up): a table whose top is z = 0; the pick bin centred at the origin
(inner floor at ``floor_thickness``); the filing bin beside it at +y, outside the camera's view; an
RGBD camera looking at the pick bin from ``camera_distance`` above its floor, tilted by
``camera_tilt`` about the world x axis (0: top-down); a free-floating parallel-jaw gripper (palm and
two fingers from :class:`binpick.gripper.Gripper`) driven through a weld to a mocap target, like a
robot under Cartesian control with a force sensor.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..camera import D435_640x480, Intrinsics, look_at
from ..errors import ConfigError
from ..geometry import make_transform, quaternion_from_matrix
from ..gripper import Gripper
from ..workspace import Bin
from .objects import ObjectSpec

__all__ = ["SimConfig", "DepthNoise", "build_mjcf", "camera_pose", "OBJECT_PREFIX", "CAMERA_BACKENDS"]

CAMERA_BACKENDS = ("auto", "egl", "osmesa", "raycast")
"""How the simulated camera renders: OpenGL (EGL or OSMesa), or ray casting, which needs no OpenGL."""
OBJECT_PREFIX = "obj_"


@dataclass(frozen=True)
class DepthNoise:
    """A RealSense-like depth noise model; ``enabled=False`` gives exact depth.

    - Gaussian noise with standard deviation ``sigma_0 + sigma_2 * z^2`` [m] (grows with distance,
      like stereo depth).
    - Stereo shadows: behind a depth edge, seen from the projector/second imager ``baseline`` [m]
      to the camera's +x, a band of ``fx * baseline * (1/z_near - 1/z_far)`` pixels is missing.
    - Edge dropout: pixels next to a depth jump larger than ``edge_jump`` [m] go missing with
      probability ``edge_dropout``.
    - Random dropout of ``dropout`` of all pixels.
    - Clustered holes (dark, shiny or out-of-range surfaces): blobs about ``hole_size`` pixels
      across covering ``hole_fraction`` of the image (real ARC tote frames lose 25-38 %).
    - Flying pixels: an edge pixel that is not dropped takes, with probability ``flying_pixels``, a
      depth between the near and the far side of its edge (the sensor mixes the two surfaces).
    """

    enabled: bool = True
    sigma_0: float = 0.0005
    sigma_2: float = 0.002
    baseline: float = 0.05
    edge_jump: float = 0.01
    edge_dropout: float = 0.5
    dropout: float = 0.005
    hole_fraction: float = 0.0
    hole_size: float = 24.0
    flying_pixels: float = 0.0

    def __post_init__(self) -> None:
        for name in ("dropout", "edge_dropout", "hole_fraction", "flying_pixels"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ConfigError(f"{name} must lie in [0, 1], got {getattr(self, name)}")
        if not self.hole_size >= 1.0:
            raise ConfigError(f"hole_size must be at least 1 pixel, got {self.hole_size}")


@dataclass(frozen=True)
class SimConfig:
    """Everything that defines the simulated cell (objects and seeds are per episode)."""

    bin: Bin = field(default_factory=Bin)
    """The pick bin; its ``T_world_bin`` is set by the world (centre of the inner floor)."""
    floor_thickness: float = 0.01
    filing_offset: tuple[float, float] = (0.0, 0.5)
    """Position (x, y) [m] of the filing bin's centre relative to the pick bin's."""
    gripper: Gripper = field(default_factory=Gripper)
    intrinsics: Intrinsics = D435_640x480
    camera_distance: float = 0.45
    """Distance [m] from the camera to the centre of the pick bin's floor."""
    camera_tilt: float = 0.0
    """Tilt [rad] of the camera about the world x axis (the paper's camera experiment: 0.4)."""
    camera_yaw: float = 0.0
    """Turn [rad] of the camera about the vertical through the point it looks at: the direction
    it is tilted from, and the bin's yaw in the image (0: image up is world +y)."""
    camera_target: tuple[float, float] = (0.0, 0.0)
    """Where (x, y) [m] the camera looks, relative to the centre of the pick bin's floor."""
    camera_backend: str = "auto"
    """``egl`` / ``osmesa`` (OpenGL, whichever MUJOCO_GL selects), ``raycast`` (no OpenGL), or
    ``auto``: OpenGL if a context can be made, else ray casting."""
    noise: DepthNoise = field(default_factory=DepthNoise)
    timestep: float = 0.002
    grip_force: float = 30.0
    """Closing force of each finger [N] (force-limited position control)."""
    finger_speed: float = 0.1
    """Free closing speed of each finger [m/s] (real parallel grippers: about 0.02-0.15).  The finger
    joints get damping ``grip_force / finger_speed``, so a finger that meets nothing closes at this
    speed and one that is blocked still squeezes with ``grip_force``.  A finger that closes much
    faster moves several millimetres per physics step and slides over the top of a thin or rounded
    object instead of pressing against its side."""
    contact_force_stop: float = 4.0
    """Approach stops when the contact force on the gripper exceeds this [N] (the force sensor)."""
    approach_speed: float = 0.4
    """[m/s] along the approach axis."""
    retract: float = 0.004
    """How far the gripper backs off after a contact stop before closing [m] (paper step 5)."""
    lift_height: float = 0.12
    """How far the object is lifted [m]."""
    hold_time: float = 0.15
    """[s] the lifted object must stay held (it stands in for the move to the filing bin)."""
    min_hold_width: float = 0.002
    """Opening [m] above which the closed gripper counts as holding something."""
    double_pick_success: bool = False
    """Whether a grasp that carries more than one object out of the pick bin (a double pick) counts
    as a success; by default it is a failure (reward 0), as a user who wants one object per pick
    counts it.  Either way every object carried goes to the filing bin."""
    object_friction_scale: float = 1.0
    """Every object's sliding friction is multiplied by this."""
    object_density_scale: float = 1.0
    object_size_scale: float = 1.0
    """Every object's size is multiplied by this (its parts, their positions and mesh vertices)."""
    """Every object's density (so its mass) is multiplied by this."""

    def __post_init__(self) -> None:
        if self.camera_backend not in CAMERA_BACKENDS:
            raise ConfigError(f"camera_backend must be auto, egl, osmesa or raycast, got {self.camera_backend!r}")
        if not 0 < self.timestep <= 0.01:
            raise ConfigError("timestep must lie in (0, 0.01] s")
        if not 0 < self.finger_speed <= 1.0:
            raise ConfigError("finger_speed must lie in (0, 1] m/s")
        if abs(self.camera_tilt) >= 1.2:
            raise ConfigError("camera_tilt must be below 1.2 rad")
        if not (self.object_friction_scale > 0 and self.object_density_scale > 0):
            raise ConfigError("object_friction_scale and object_density_scale must be positive")

    @property
    def T_world_bin(self) -> np.ndarray:
        """(4, 4) pose of the pick bin frame (centre of the inner floor) in the world."""
        return make_transform(np.eye(3), [0.0, 0.0, self.floor_thickness])

    def placed_bin(self) -> Bin:
        """The pick bin with its pose in the world."""
        return Bin(self.bin.inner_size, self.bin.wall_height, self.bin.wall_thickness, self.T_world_bin)


def camera_pose(config: SimConfig) -> np.ndarray:
    """T_world_cam (4, 4) of the simulated camera (OpenCV optical frame)."""
    target = config.T_world_bin[:3, 3] + np.array([*config.camera_target, 0.0])
    tilt, yaw = config.camera_tilt, config.camera_yaw
    up = np.array([-math.sin(yaw), math.cos(yaw), 0.0])  # world +y turned by yaw about z
    eye = target + config.camera_distance * (math.cos(tilt) * np.array([0.0, 0.0, 1.0]) - math.sin(tilt) * up)
    return look_at(eye, target, image_up_world=up)


def _vec(values) -> str:
    return " ".join(f"{float(v):.6g}" for v in values)


def _bin_geoms(prefix: str, centre: np.ndarray, bin: Bin, floor: float, rgba: str) -> list[str]:
    lx, ly = bin.inner_size
    t, h = bin.wall_thickness, bin.wall_height
    cx, cy, cz = centre  # centre of the inner floor
    geoms = [
        f'<geom name="{prefix}_floor" type="box" pos="{_vec((cx, cy, cz - floor / 2))}" '
        f'size="{_vec((lx / 2 + t, ly / 2 + t, floor / 2))}" rgba="{rgba}"/>'
    ]
    walls = [
        ((cx + lx / 2 + t / 2, cy), (t / 2, ly / 2 + t)),
        ((cx - lx / 2 - t / 2, cy), (t / 2, ly / 2 + t)),
        ((cx, cy + ly / 2 + t / 2), (lx / 2, t / 2)),
        ((cx, cy - ly / 2 - t / 2), (lx / 2, t / 2)),
    ]
    for i, ((x, y), (sx, sy)) in enumerate(walls if h > 0 else []):  # no walls: a plate (the clutter protocol's table)
        geoms.append(
            f'<geom name="{prefix}_wall{i}" type="box" pos="{_vec((x, y, cz + h / 2))}" '
            f'size="{_vec((sx, sy, h / 2))}" rgba="{rgba}"/>'
        )
    return geoms


def _gripper_xml(gripper: Gripper, config: SimConfig) -> tuple[str, str]:
    """(body XML, actuator XML) of the free-floating hand; its body frame is the grasp (TCP) frame."""
    d_l, t, w = gripper.finger_length, gripper.finger_thickness, gripper.finger_width
    half_stroke = gripper.max_stroke / 2
    palm = (gripper.palm_half_length, gripper.palm_half_depth, gripper.palm_height / 2)
    finger = (t / 2, w / 2, d_l / 2)
    damping = config.grip_force / config.finger_speed  # [N s/m]: the free closing speed (SimConfig.finger_speed)
    body = f'''
    <body name="target" mocap="true" pos="0 0 1"/>
    <body name="hand" pos="0 0 1" gravcomp="1">
      <freejoint name="hand_free"/>
      <geom name="palm" type="box" pos="0 0 {d_l + palm[2]:.6g}" size="{_vec(palm)}" mass="0.7" rgba="0.85 0.85 0.9 1"/>
      <body name="finger_left" gravcomp="1">
        <joint name="finger_left" type="slide" axis="-1 0 0" range="0 {half_stroke:.6g}"
               damping="{damping:.6g}" armature="0.05"/>
        <geom name="finger_left" type="box" pos="{-t / 2:.6g} 0 {d_l / 2:.6g}" size="{_vec(finger)}" mass="0.05"
              friction="1.2 0.02 0.001" condim="4" rgba="0.2 0.2 0.25 1"/>
      </body>
      <body name="finger_right" gravcomp="1">
        <joint name="finger_right" type="slide" axis="1 0 0" range="0 {half_stroke:.6g}"
               damping="{damping:.6g}" armature="0.05"/>
        <geom name="finger_right" type="box" pos="{t / 2:.6g} 0 {d_l / 2:.6g}" size="{_vec(finger)}" mass="0.05"
              friction="1.2 0.02 0.001" condim="4" rgba="0.2 0.2 0.25 1"/>
      </body>
    </body>'''
    kp = 2000.0
    actuators = f'''
    <position name="finger_left" joint="finger_left" kp="{kp}" ctrlrange="0 {half_stroke:.6g}"
              forcerange="{-config.grip_force:.6g} {config.grip_force:.6g}"/>
    <position name="finger_right" joint="finger_right" kp="{kp}" ctrlrange="0 {half_stroke:.6g}"
              forcerange="{-config.grip_force:.6g} {config.grip_force:.6g}"/>'''
    return body, actuators


def _object_xml(index: int, spec: ObjectSpec, pos, quat) -> tuple[str, list[str]]:
    """(body XML, mesh asset XML lines) of one object."""
    assets, geoms = [], []
    rgba = _vec(spec.rgba)
    for k, part in enumerate(spec.parts):
        common = (
            f'pos="{_vec(part.pos)}" quat="{_vec(part.quat)}" rgba="{rgba}" density="{spec.density:.6g}" '
            f'friction="{spec.friction:.6g} 0.005 0.002" condim="6"'
        )
        if part.kind == "mesh":
            mesh_name = f"{OBJECT_PREFIX}{index}_mesh{k}"
            assets.append(f'<mesh name="{mesh_name}" vertex="{_vec(np.asarray(part.vertices).ravel())}"/>')
            geoms.append(f'<geom type="mesh" mesh="{mesh_name}" {common}/>')
        else:
            geoms.append(f'<geom type="{part.kind}" size="{_vec(part.size)}" {common}/>')
    body = (
        f'<body name="{OBJECT_PREFIX}{index}" pos="{_vec(pos)}" quat="{_vec(quat)}"><freejoint/>{"".join(geoms)}</body>'
    )
    return body, assets


def _objects_xml(objects: list[ObjectSpec], poses: list[tuple[np.ndarray, np.ndarray]]) -> tuple[list[str], list[str]]:
    """The objects' bodies and the mesh assets they use (MJCF lines)."""
    bodies, assets = [], []
    for i, (spec, (pos, q)) in enumerate(zip(objects, poses)):
        body, mesh_assets = _object_xml(i, spec, pos, q)
        bodies.append(body)
        assets.extend(mesh_assets)
    return bodies, assets


def build_mjcf(config: SimConfig, objects: list[ObjectSpec], poses: list[tuple[np.ndarray, np.ndarray]]) -> str:
    """MJCF text of the cell with ``objects`` at initial ``poses`` (position (3,), quaternion (4,)).

    Friction: elliptic cones and 4 no-slip iterations, so a grasp holds or slips where Coulomb's
    law says (tests/test_sim.py).  MuJoCo's default soft, pyramidal friction lets an object creep
    out of a firm grip whose contact normals lean 15 deg off the closing direction, which no
    rubber-padded gripper would drop: lying cylinders and spheres then failed unless the fingertips
    reached below their equator.  (``impratio`` above 1 made dropped objects explode out of the
    bin; pyramidal cones with no-slip still let go too early.)
    """
    bin_centre = config.T_world_bin[:3, 3]
    filing_centre = bin_centre + np.array([*config.filing_offset, 0.0])
    T_cam = camera_pose(config)
    # MuJoCo cameras look along -z with y up: the OpenCV frame with y and z flipped.
    quat = quaternion_from_matrix(T_cam[:3, :3] @ np.diag([1.0, -1.0, -1.0]))
    fovy = math.degrees(2.0 * math.atan(0.5 * config.intrinsics.height / config.intrinsics.fy))
    hand, actuators = _gripper_xml(config.gripper, config)
    bodies, assets = _objects_xml(objects, poses)
    width, height = config.intrinsics.width, config.intrinsics.height
    structure = _bin_geoms("bin", bin_centre, config.bin, config.floor_thickness, "0.3 0.4 0.7 1") + _bin_geoms(
        "filing", filing_centre, config.bin, config.floor_thickness, "0.4 0.6 0.4 1"
    )
    newline = "\n    "
    return f'''<mujoco model="binpick">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{config.timestep:.6g}" integrator="implicitfast" cone="elliptic" noslip_iterations="4"
          iterations="30" ls_iterations="10"/>
  <size memory="64M"/>
  <visual>
    <global offwidth="{width}" offheight="{height}"/>
    <map znear="0.02" zfar="5"/>
    <quality shadowsize="0"/>
    <headlight ambient="0.5 0.5 0.5" diffuse="0.5 0.5 0.5"/>
  </visual>
  <default>
    <geom solref="0.01 1" solimp="0.95 0.99 0.001"/>
  </default>
  <asset>
    {newline.join(assets)}
  </asset>
  <worldbody>
    <light directional="true" pos="0 0 2" dir="0 0 -1" diffuse="0.4 0.4 0.4"/>
    <geom name="table" type="box" pos="0 0 -0.02" size="1.5 1.5 0.02" rgba="0.45 0.38 0.3 1"/>
    {newline.join(structure)}
    <camera name="rgbd" pos="{_vec(T_cam[:3, 3])}" quat="{_vec(quat)}" fovy="{fovy:.8g}"/>
    {hand}
    {newline.join(bodies)}
  </worldbody>
  <contact>
    <exclude body1="finger_left" body2="finger_right"/>
  </contact>
  <equality>
    <weld name="hand_weld" body1="target" body2="hand" relpose="0 0 0 1 0 0 0" solref="0.01 1"/>
  </equality>
  <actuator>{actuators}
  </actuator>
</mujoco>
'''
