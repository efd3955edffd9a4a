"""A second simulator, written by others: PyBullet's physics, renderer and objects behind the Cell protocol.

An evaluation cell for what our MuJoCo world cannot tell us about itself: the clutter-removal
protocol of VGN (Breyer et al., CoRL 2020; ethz-asl/vgn, PyBullet), re-implemented here from its
description, not its code.  ``reset(seed, count)`` drops ``count`` objects in a pile onto a
table's 0.30 x 0.30 m workspace (``pile``) or stands them upright side by side (``packed``);
``observe()`` renders one top-down depth and colour frame with PyBullet's own software renderer;
``execute(command)`` runs the primitive as :mod:`binpick.sim.primitive` does: pre-grasp 10 cm back
along the approach (a collision there fails the grasp), approach until the pose or a contact
force, retract, close with the grip force, lift 12 cm; success when an object rose with the jaws
still open.  Objects that leave the table are removed; :meth:`BulletCell.remaining` counts those
left.  The objects are PyBullet's ``random_urdfs`` (those numbered 900 and up: our
``pybullet-test``, never trained on) or URDF folders of the user's.

Needs the optional ``pybullet`` package (extra ``objects``); never imports mujoco or torch.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..camera import Camera, Intrinsics, look_at
from ..cell.protocol import GraspCommand, GraspOutcome
from ..errors import UsageError
from ..frame import RGBDFrame
from ..geometry import make_transform
from ..gripper import Gripper
from ..workspace import Bin
from .hand import BulletHand, _xyzw

__all__ = ["BulletCell", "BulletConfig", "held_out_objects"]

_STEP = 1.0 / 240.0  # [s] PyBullet's default time step


@dataclass(frozen=True)
class BulletConfig:
    """One PyBullet cell (lengths [m], forces [N], angles [rad])."""

    scene: str = "pile"
    """``pile`` (dropped from above the centre) or ``packed`` (upright, side by side)."""
    workspace: float = 0.30
    """Side of the square workspace on the table."""
    camera_height: float = 0.60
    """The camera looks straight down at the workspace's centre from this high."""
    image_size: tuple[int, int] = (640, 480)
    vertical_fov: float = math.radians(58.0)
    """Of the camera (a D435's depth stream is about 58 deg)."""
    grip_force: float = 30.0
    contact_force_stop: float = 4.0
    """The approach stops when the hand's contacts push back harder than this."""
    object_scale: float = 1.0
    pre_grasp: float = 0.10
    lift: float = 0.12
    min_hold_width: float = 0.002

    def __post_init__(self) -> None:
        if self.scene not in ("pile", "packed"):
            from ..errors import ConfigError

            raise ConfigError(f"scene must be pile or packed, got {self.scene!r}")


def held_out_objects() -> list[Path]:
    """PyBullet's ``random_urdfs`` numbered 900 and up (our ``pybullet-test``): the URDF files."""
    data = _bullet()[1]
    folder = Path(data.getDataPath()) / "random_urdfs"
    return sorted(p / f"{p.name}.urdf" for p in folder.iterdir() if p.name.isdigit() and int(p.name) >= 900)


def _bullet():
    try:
        import pybullet
        import pybullet_data
    except ImportError:
        raise UsageError(
            "the PyBullet cell needs the optional pybullet package: pip install 'binpick[objects]'"
        ) from None
    return pybullet, pybullet_data


class BulletCell:
    """The clutter-removal cell in PyBullet (see the module docstring); a :class:`binpick.cell.Cell`."""

    def __init__(self, config: BulletConfig = BulletConfig(), gripper: Gripper | None = None, objects=None):
        self.p, data = _bullet()
        self.config, self.gripper = config, gripper or Gripper()
        self.objects = list(objects) if objects is not None else held_out_objects()
        self.bin = Bin((config.workspace, config.workspace), 0.0)
        """The workspace on the table (no walls), centred at the world's origin, z up."""
        self.client = self.p.connect(self.p.DIRECT)
        self.p.setAdditionalSearchPath(data.getDataPath(), physicsClientId=self.client)
        self._bodies: list[int] = []
        self._hand: BulletHand | None = None
        width, height = config.image_size
        focal = 0.5 * height / math.tan(0.5 * config.vertical_fov)
        self.camera = Camera(
            Intrinsics(width, height, focal, focal, (width - 1) / 2, (height - 1) / 2),
            look_at((0.0, 0.0, config.camera_height), (0.0, 0.0, 0.0)),
        )

    # ------------------------------------------------------------------ scene

    def reset(self, seed: int | None = None, count: int | None = None) -> int:
        """A new scene of ``count`` objects (default 5) drawn with ``seed``; returns how many stay on the table."""
        p, client, rng = self.p, self.client, np.random.default_rng(seed)
        p.resetSimulation(physicsClientId=client)
        p.setGravity(0, 0, -9.81, physicsClientId=client)
        p.loadURDF("plane.urdf", physicsClientId=client)
        self._hand = BulletHand(p, client, self.gripper, self.config.grip_force)
        chosen = rng.choice(len(self.objects), size=count or 5, replace=len(self.objects) < (count or 5))
        self._bodies = []
        for k, index in enumerate(chosen):
            self._bodies.append(self._drop(self.objects[int(index)], k, rng))
            self._settle(0.3)
        self._settle(1.0)
        self._remove_fallen()
        return self.remaining()

    def _drop(self, urdf: Path, k: int, rng: np.random.Generator) -> int:
        p, client, half = self.p, self.client, 0.5 * self.config.workspace
        if self.config.scene == "pile":
            position = [*rng.uniform(-0.05, 0.05, 2), 0.15 + 0.05 * k]
            rotation = _random_rotation(rng)
        else:  # packed: upright, on a jittered grid
            column, row = k % 3, k // 3
            position = [
                (column - 1) * 0.09 + rng.uniform(-0.01, 0.01),
                (row - 1) * 0.09 + rng.uniform(-0.01, 0.01),
                0.1,
            ]
            rotation = _yaw(rng.uniform(-math.pi, math.pi))
        position = list(np.clip(position, [-half, -half, 0.0], [half, half, 1.0]))
        return p.loadURDF(
            str(urdf), position, _xyzw(rotation), globalScaling=self.config.object_scale, physicsClientId=client
        )

    def _settle(self, seconds: float) -> None:
        for _ in range(int(seconds / _STEP)):
            self.p.stepSimulation(physicsClientId=self.client)

    def _position(self, body: int) -> np.ndarray:
        return np.array(self.p.getBasePositionAndOrientation(body, physicsClientId=self.client)[0])

    def _remove_fallen(self) -> None:
        """Objects off the table's workspace (with a 5 cm margin) or below it are taken out."""
        limit = 0.5 * self.config.workspace + 0.05
        for body in list(self._bodies):
            x, y, z = self._position(body)
            if abs(x) > limit or abs(y) > limit or z < -0.05:
                self.p.removeBody(body, physicsClientId=self.client)
                self._bodies.remove(body)

    def remaining(self) -> int:
        """How many objects are still on the workspace."""
        return len(self._bodies)

    # ------------------------------------------------------------------ camera

    def observe(self) -> RGBDFrame:
        """One top-down frame: depth [m] along the optical axis (the renderer's z-buffer, linearised), colour."""
        p, intrinsics = self.p, self.camera.intrinsics
        T = self.camera.T_world_cam
        eye, forward, up = T[:3, 3], T[:3, 2], -T[:3, 1]
        near, far = 0.05, 3.0
        view = p.computeViewMatrix(list(eye), list(eye + forward), list(up), physicsClientId=self.client)
        projection = p.computeProjectionMatrixFOV(
            math.degrees(self.config.vertical_fov), intrinsics.width / intrinsics.height, near, far,
            physicsClientId=self.client,
        )  # fmt: skip
        _, _, rgba, buffer, _ = p.getCameraImage(
            intrinsics.width, intrinsics.height, view, projection, renderer=p.ER_TINY_RENDERER,
            physicsClientId=self.client,
        )  # fmt: skip
        buffer = np.asarray(buffer, dtype=np.float64).reshape(intrinsics.height, intrinsics.width)
        depth = (far * near / (far - (far - near) * buffer)).astype(np.float32)
        depth[buffer >= 1.0] = np.nan
        color = np.asarray(rgba, dtype=np.uint8).reshape(intrinsics.height, intrinsics.width, 4)[..., :3]
        return RGBDFrame(depth, self.camera, np.ascontiguousarray(color))

    # ------------------------------------------------------------------ the primitive

    def execute(self, command: GraspCommand) -> GraspOutcome:
        """The grasp primitive (see the module docstring)."""
        started, hand, cfg = time.perf_counter(), self._hand, self.config
        heights = {body: self._position(body)[2] for body in self._bodies}
        back = make_transform(np.eye(3), (0.0, 0.0, cfg.pre_grasp))
        hand.place(command.T_world_grasp @ back, command.width)
        self.p.stepSimulation(physicsClientId=self.client)
        if self._touching():
            hand.park()
            return GraspOutcome(0, 0.0, collisions=("object",), details={"failed": "pre-grasp collision"},
                                duration=time.perf_counter() - started)  # fmt: skip
        stop = self._approach(command.T_world_grasp)
        hand.close()
        self._settle(0.5)
        lifted_pose = make_transform(np.eye(3), (0.0, 0.0, cfg.lift)) @ command.T_world_grasp
        self._follow(command.T_world_grasp, lifted_pose, 60)
        self._settle(0.3)
        return self._judged(heights, stop, started)

    def _touching(self) -> bool:
        return bool(self.p.getContactPoints(bodyA=self._hand.body, physicsClientId=self.client))

    def _approach(self, T_world_grasp: np.ndarray) -> float:
        """Along -z of the grasp frame from the pre-grasp; returns how far short it stopped [m]."""
        steps = 50
        for k in range(1, steps + 1):
            along = self.config.pre_grasp * (1.0 - k / steps)
            target = T_world_grasp @ make_transform(np.eye(3), (0.0, 0.0, along))
            self._hand.move(target)
            for _ in range(4):
                self.p.stepSimulation(physicsClientId=self.client)
            pushed = sum(c[9] for c in self.p.getContactPoints(bodyA=self._hand.body, physicsClientId=self.client))
            if pushed > self.config.contact_force_stop:
                retreat = T_world_grasp @ make_transform(np.eye(3), (0.0, 0.0, along + 0.004))
                self._hand.move(retreat)
                self._settle(0.1)
                return along
        return 0.0

    def _follow(self, start: np.ndarray, goal: np.ndarray, steps: int) -> None:
        for k in range(1, steps + 1):
            pose = start.copy()
            pose[:3, 3] = start[:3, 3] + (goal[:3, 3] - start[:3, 3]) * k / steps
            self._hand.move(pose)
            for _ in range(4):
                self.p.stepSimulation(physicsClientId=self.client)

    def _judged(self, heights: dict, stop: float, started: float) -> GraspOutcome:
        """The outcome after the lift; what was carried is taken away, the hand parked."""
        opening = self._hand.opening()
        rose = [b for b in self._bodies if self._position(b)[2] > heights[b] + 0.5 * self.config.lift]
        held = opening > self.config.min_hold_width and bool(rose)
        for body in rose:
            self.p.removeBody(body, physicsClientId=self.client)
            self._bodies.remove(body)
        self._hand.park()
        self._settle(0.2)
        self._remove_fallen()
        reward = int(held and len(rose) == 1)  # a double pick is a failure, as in our cell
        return GraspOutcome(
            reward, max(opening, 0.0), object_id=str(rose[0]) if rose else None, stop_height=stop,
            objects_lifted=len(rose), duration=time.perf_counter() - started,
        )  # fmt: skip

    def close(self) -> None:
        """Disconnect from PyBullet."""
        self.p.disconnect(physicsClientId=self.client)


def _random_rotation(rng: np.random.Generator) -> np.ndarray:
    q = rng.normal(size=4)
    w, x, y, z = q / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def _yaw(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
