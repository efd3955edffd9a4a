"""Analytic synthetic bin scenes, ray-cast exactly: known geometry for tests and the demo.

A :class:`SyntheticScene` is a bin (floor and four walls) on a table with boxes and spheres in
it.  :meth:`SyntheticScene.render` casts one ray per pixel of a :class:`~binpick.camera.Camera`
and returns an :class:`~binpick.frame.RGBDFrame` whose depth is exact (no noise), so tests can
compare orthographic images and controller outputs with hand-computed values.  This needs no
simulator; the MuJoCo world (``binpick.sim``) is the physical counterpart.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .camera import Camera
from .frame import RGBDFrame
from .geometry import rot_z
from .workspace import Bin

__all__ = ["Box", "Sphere", "SyntheticScene"]


@dataclass(frozen=True)
class Box:
    """A box in the ``bin`` frame: centre (3,) [m], half extents (3,) [m], yaw [rad] about z."""

    centre: tuple[float, float, float]
    half_extents: tuple[float, float, float]
    yaw: float = 0.0
    color: tuple[int, int, int] = (200, 80, 60)


@dataclass(frozen=True)
class Sphere:
    """A sphere in the ``bin`` frame: centre (3,) [m] and radius [m]."""

    centre: tuple[float, float, float]
    radius: float
    color: tuple[int, int, int] = (60, 160, 90)


_FLOOR_COLOR = (150, 150, 150)
_WALL_COLOR = (70, 90, 160)
_TABLE_COLOR = (110, 90, 70)


def _ray_box(origin: np.ndarray, directions: np.ndarray, box: Box) -> np.ndarray:
    """Ray parameter t (N,) of the first hit with t > 0, inf for a miss (slab method)."""
    rotation = rot_z(box.yaw)
    local_origin = rotation.T @ (origin - np.asarray(box.centre))
    local_dir = directions @ rotation  # == (R^T d) for each row
    half = np.asarray(box.half_extents)
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = (-half - local_origin) / local_dir
        t2 = (half - local_origin) / local_dir
    t_near = np.nanmax(np.minimum(t1, t2), axis=1)
    t_far = np.nanmin(np.maximum(t1, t2), axis=1)
    hit = (t_far >= t_near) & (t_far > 0)
    return np.where(hit, np.where(t_near > 0, t_near, t_far), np.inf)


def _ray_sphere(origin: np.ndarray, directions: np.ndarray, sphere: Sphere) -> np.ndarray:
    offset = origin - np.asarray(sphere.centre)
    a = np.einsum("ij,ij->i", directions, directions)
    b = 2.0 * directions @ offset
    c = offset @ offset - sphere.radius**2
    disc = b * b - 4 * a * c
    root = np.sqrt(np.maximum(disc, 0.0))
    t_near = (-b - root) / (2 * a)
    t_far = (-b + root) / (2 * a)
    t = np.where(t_near > 0, t_near, t_far)
    return np.where((disc >= 0) & (t > 0), t, np.inf)


@dataclass(frozen=True)
class SyntheticScene:
    """A bin with objects; everything in the ``bin`` frame, the bin placed by ``bin.T_world_bin``."""

    bin: Bin = field(default_factory=Bin)
    boxes: tuple[Box, ...] = ()
    spheres: tuple[Sphere, ...] = ()
    floor_thickness: float = 0.005

    def _structure(self) -> list[Box]:
        """Floor, walls and table as boxes (in the bin frame)."""
        lx, ly = self.bin.inner_size
        t, h, f = self.bin.wall_thickness, self.bin.wall_height, self.floor_thickness
        return [
            Box((0.0, 0.0, -f / 2), (lx / 2 + t, ly / 2 + t, f / 2), color=_FLOOR_COLOR),
            Box((lx / 2 + t / 2, 0.0, h / 2), (t / 2, ly / 2 + t, h / 2), color=_WALL_COLOR),
            Box((-lx / 2 - t / 2, 0.0, h / 2), (t / 2, ly / 2 + t, h / 2), color=_WALL_COLOR),
            Box((0.0, ly / 2 + t / 2, h / 2), (lx / 2, t / 2, h / 2), color=_WALL_COLOR),
            Box((0.0, -ly / 2 - t / 2, h / 2), (lx / 2, t / 2, h / 2), color=_WALL_COLOR),
            Box((0.0, 0.0, -f - 0.01), (2.0, 2.0, 0.01), color=_TABLE_COLOR),
        ]

    def render(self, camera: Camera) -> RGBDFrame:
        """Exact depth [m] and colour of the scene seen by ``camera``; NaN where a ray hits nothing."""
        T_bin_cam = np.linalg.inv(self.bin.T_world_bin) @ camera.T_world_cam
        rays_cam = camera.intrinsics.rays().reshape(-1, 3).astype(np.float64)
        directions = rays_cam @ T_bin_cam[:3, :3].T  # camera-z = 1, so t is the depth
        origin = T_bin_cam[:3, 3]
        shapes = [*self._structure(), *self.boxes, *self.spheres]
        best = np.full(directions.shape[0], np.inf)
        owner = np.full(directions.shape[0], -1)
        for index, shape in enumerate(shapes):
            t = (
                _ray_box(origin, directions, shape)
                if isinstance(shape, Box)
                else _ray_sphere(origin, directions, shape)
            )
            closer = t < best
            best[closer] = t[closer]
            owner[closer] = index
        palette = np.array([s.color for s in shapes] + [(0, 0, 0)], dtype=np.uint8)
        height, width = camera.intrinsics.shape
        depth = np.where(np.isfinite(best), best, np.nan).astype(np.float32).reshape(height, width)
        color = palette[owner].reshape(height, width, 3)
        return RGBDFrame(depth, camera, color)

    @classmethod
    def random(cls, rng: np.random.Generator, count: int, bin: Bin | None = None) -> "SyntheticScene":
        """``count`` objects resting on the floor at random places (they may overlap)."""
        bin = bin or Bin()
        boxes, spheres = [], []
        limit = bin.half_extents - 0.03
        for _ in range(count):
            x, y = rng.uniform(-limit, limit)
            if rng.random() < 0.75:
                half = rng.uniform([0.01, 0.01, 0.008], [0.035, 0.02, 0.03])
                color = tuple(int(v) for v in rng.integers(60, 255, 3))
                boxes.append(
                    Box(
                        (float(x), float(y), float(half[2])),
                        tuple(float(h) for h in half),
                        float(rng.uniform(-np.pi, np.pi)),
                        color,
                    )
                )
            else:
                radius = float(rng.uniform(0.012, 0.025))
                spheres.append(
                    Sphere((float(x), float(y), radius), radius, tuple(int(v) for v in rng.integers(60, 255, 3)))
                )
        return cls(bin, tuple(boxes), tuple(spheres))

    def top_surface(self, points_bin: np.ndarray) -> np.ndarray:
        """Exact height [m] of the topmost surface above (x, y) of points (N, 2 or 3) in the bin frame."""
        points = np.asarray(points_bin, dtype=float).reshape(-1, points_bin.shape[-1])
        origin_height = 10.0
        heights = np.full(points.shape[0], -np.inf)
        down = np.array([0.0, 0.0, -1.0])
        for i, (x, y) in enumerate(points[:, :2]):
            origin = np.array([x, y, origin_height])
            for shape in [*self._structure(), *self.boxes, *self.spheres]:
                hit = (
                    _ray_box(origin, down[None], shape)
                    if isinstance(shape, Box)
                    else _ray_sphere(origin, down[None], shape)
                )
                heights[i] = max(heights[i], origin_height - hit[0])
        return heights
