"""Orthographic images and their layout: :class:`OrthoSpec` (plane, resolution, size) and :class:`OrthoImage`.

See :mod:`binpick.ortho` for the pixel <-> plane convention.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import cv2
import numpy as np

from ..errors import ConfigError
from ..geometry import as_transform, invert_transform, make_transform, transform_points
from ..workspace import Bin

__all__ = ["OrthoSpec", "OrthoImage", "fill_small_holes", "plane_pose_from_points"]


@dataclass(frozen=True)
class OrthoSpec:
    """What an orthographic image shows and at what resolution.

    Attributes
    ----------
    size
        (size_x, size_y) [m] of the imaged rectangle, centred on the plane origin.
    pixels_per_metre
        Resolution [px/m].  The paper's network sees about 320 px/m (3.1 mm per pixel).
    height_range
        (min, max) height above the plane [m]; points outside are dropped (below: the floor's
        underside and sensor noise; above: the robot, the camera mount).
    T_world_plane
        (4, 4) float64 pose of the ``plane`` frame in the world: origin at the rectangle's centre
        on the plane, z along the plane normal towards the camera.
    """

    size: tuple[float, float] = (0.32, 0.22)
    pixels_per_metre: float = 320.0
    height_range: tuple[float, float] = (-0.01, 0.25)
    T_world_plane: np.ndarray = field(default_factory=lambda: np.eye(4), compare=False)

    def __post_init__(self) -> None:
        if len(self.size) != 2 or min(self.size) <= 0:
            raise ConfigError(f"size must be two positive lengths [m], got {self.size}")
        if not self.pixels_per_metre > 0:
            raise ConfigError(f"pixels_per_metre must be positive, got {self.pixels_per_metre}")
        low, high = self.height_range
        if not low < high:
            raise ConfigError(f"height_range must be (min, max) with min < max, got {self.height_range}")
        rows, cols = self.shape
        if rows < 1 or cols < 1:
            raise ConfigError(f"size {self.size} m at {self.pixels_per_metre} px/m gives no pixel")
        if rows * cols > 50_000_000:
            raise ConfigError(f"{rows}x{cols} px is implausibly large (size in mm, or px/m too high?)")
        object.__setattr__(self, "size", tuple(float(v) for v in self.size))
        object.__setattr__(self, "height_range", (float(low), float(high)))
        transform = as_transform(self.T_world_plane, "T_world_plane").copy()
        transform.setflags(write=False)
        object.__setattr__(self, "T_world_plane", transform)

    @property
    def shape(self) -> tuple[int, int]:
        """(rows, cols) of the image."""
        return (int(round(self.size[1] * self.pixels_per_metre)), int(round(self.size[0] * self.pixels_per_metre)))

    @property
    def metres_per_pixel(self) -> float:
        return 1.0 / self.pixels_per_metre

    @classmethod
    def for_bin(
        cls,
        bin: Bin,
        pixels_per_metre: float = 320.0,
        margin: float = 0.02,
        height_range: tuple[float, float] | None = None,
    ) -> "OrthoSpec":
        """An image on the bin's floor covering its inner footprint plus ``margin`` [m] all round.

        The default height range runs from 1 cm below the floor to 15 cm above the rim; for a bin
        without walls (a region of a table) from 5 cm below, so the image also shows a table or
        ground that lies a little lower around the region.
        """
        size = (bin.inner_size[0] + 2 * margin, bin.inner_size[1] + 2 * margin)
        if height_range is None:
            height_range = (-0.01 if bin.wall_height > 0 else -0.05, bin.wall_height + 0.15)
        return cls(size, pixels_per_metre, height_range, bin.T_world_bin)

    def reaching_up_to(self, T_world_cam: np.ndarray, below: float = 0.01) -> "OrthoSpec":
        """This spec with its height range raised to ``below`` [m] under the camera at ``T_world_cam``
        (4, 4), where it is higher than the range's top: whatever the camera measures over the bin is
        kept (a 16 cm box on a table without walls, a tall object in a low tray), nothing above it exists."""
        camera_height = float((invert_transform(self.T_world_plane) @ T_world_cam)[2, 3])
        low, high = self.height_range
        if camera_height - below <= high:
            return self
        return replace(self, height_range=(low, camera_height - below))

    def pixel_to_plane(self, row, col) -> tuple[np.ndarray, np.ndarray]:
        """Plane coordinates (x, y) [m] of pixel positions (float, any shape)."""
        rows, cols = self.shape
        p = self.pixels_per_metre
        return (np.asarray(col, dtype=float) - (cols - 1) / 2.0) / p, (
            (rows - 1) / 2.0 - np.asarray(row, dtype=float)
        ) / p

    def plane_to_pixel(self, x, y) -> tuple[np.ndarray, np.ndarray]:
        """Continuous pixel position (row, col) of plane coordinates (x, y) [m]."""
        rows, cols = self.shape
        p = self.pixels_per_metre
        return (rows - 1) / 2.0 - np.asarray(y, dtype=float) * p, np.asarray(x, dtype=float) * p + (cols - 1) / 2.0

    def plane_to_world(self, points_plane: np.ndarray) -> np.ndarray:
        """(..., 3) plane-frame points [m] to world points [m] (float64)."""
        return transform_points(self.T_world_plane, points_plane)

    def world_to_plane(self, points_world: np.ndarray) -> np.ndarray:
        """(..., 3) world points [m] to plane-frame points [m] (float64)."""
        return transform_points(invert_transform(self.T_world_plane), points_world)

    def cell_centres_world(self) -> np.ndarray:
        """(rows, cols, 3) float64 world coordinates [m] of the cell centres on the plane."""
        rows, cols = self.shape
        x, y = self.pixel_to_plane(*np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij"))
        return self.plane_to_world(np.stack([x, y, np.zeros_like(x)], axis=-1))

    def bin_interior(self, bin: Bin, margin: float = 0.0) -> np.ndarray:
        """(rows, cols) bool: cells whose centre lies over the bin's inner floor (shrunk by margin)."""
        rows, cols = self.shape
        return bin.contains(self.cell_centres_world().reshape(-1, 3), margin).reshape(rows, cols)


@dataclass(frozen=True, eq=False)
class OrthoImage:
    """An orthographic RGBD image.

    Attributes
    ----------
    height
        (rows, cols) float32 height above the plane [m]; NaN = unknown (no point seen).
    color
        (rows, cols, 3) uint8 RGB of the winning point, or None; black where unknown.
    spec
        The :class:`OrthoSpec` it was rendered with (frame, resolution, height range).
    """

    height: np.ndarray
    spec: OrthoSpec
    color: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.height.shape != self.spec.shape or self.height.dtype != np.float32:
            raise ConfigError(
                f"height must be float32 of shape {self.spec.shape}, got {self.height.dtype} {self.height.shape}"
            )
        if self.color is not None and (self.color.shape != self.spec.shape + (3,) or self.color.dtype != np.uint8):
            raise ConfigError(f"color must be uint8 of shape {self.spec.shape + (3,)}, got {self.color.shape}")

    @property
    def known(self) -> np.ndarray:
        """(rows, cols) bool: cells with a measured height."""
        return np.isfinite(self.height)

    @property
    def known_fraction(self) -> float:
        return float(self.known.mean())

    def masked(
        self, keep: np.ndarray, fill_height: float = np.nan, fill_color=(0, 0, 0), taller_than_fill: float | None = None
    ) -> "OrthoImage":
        """A copy in which cells where ``keep`` is False are painted with ``fill_height`` [m].

        Typical use: ``image.masked(spec.bin_interior(bin), fill_height=bin.wall_height)`` paints
        everything outside the bin as solid rim, so that neither the network nor the controller
        plans into the walls; ``fill_height=nan`` marks it unknown instead.  ``taller_than_fill``
        [m]: outside cells measured more than this above ``fill_height`` keep their height (what
        stands beyond the rim, taller than it, is an obstacle as tall as it is).
        """
        keep = np.asarray(keep, dtype=bool)
        if keep.shape != self.spec.shape:
            raise ValueError(f"mask must have shape {self.spec.shape}, got {keep.shape}")
        height = self.height.copy()
        paint = ~keep
        if taller_than_fill is not None:
            paint &= ~(np.nan_to_num(height, nan=-np.inf) > fill_height + taller_than_fill)
        height[paint] = np.float32(fill_height)
        color = None
        if self.color is not None:
            color = self.color.copy()
            color[paint] = np.asarray(fill_color, dtype=np.uint8)
        return OrthoImage(height, self.spec, color)


# --------------------------------------------------------------------------------------------
# The z-buffer.  Both kernels transform each point into the plane frame, drop it if it lies
# outside the height range or the rectangle, and keep per cell the highest point (first one on a
# tie) and its index.  A single fused loop avoids materialising the transformed cloud, and the
# plane -> pixel scaling is folded into the rotation rows (``projection``: row 0 gives the column,
# row 1 the row, row 2 the height).


def plane_pose_from_points(origin_world, normal_world, x_hint_world=(1.0, 0.0, 0.0)) -> np.ndarray:
    """T_world_plane (4, 4) for a plane through ``origin_world`` with normal ``normal_world``.

    The plane's x axis is ``x_hint_world`` projected onto the plane (so that the orthographic
    image keeps a chosen world direction along its columns).
    """
    normal = np.asarray(normal_world, dtype=float)
    normal = normal / np.linalg.norm(normal)
    x_axis = np.asarray(x_hint_world, dtype=float)
    x_axis = x_axis - normal * (x_axis @ normal)
    if np.linalg.norm(x_axis) < 1e-6:
        raise ValueError("x_hint_world is parallel to the plane normal")
    x_axis /= np.linalg.norm(x_axis)
    rotation = np.stack([x_axis, np.cross(normal, x_axis), normal], axis=1)
    return make_transform(rotation, origin_world)


def fill_small_holes(height: np.ndarray, radius_cells: int = 3) -> np.ndarray:
    """(H, W) float32 heights [m] with unknown cells (NaN) within ``radius_cells`` of a measured
    cell given the highest height measured around them; larger holes stay unknown.

    Conservative for the controller: a missing cell under a finger pad is taken to be as high as
    its highest neighbour, never as the floor, so losing a few pixels moves the landing height by
    no more than the surface varies locally instead of dropping it to the next measured cell.
    Grown one cell per step (a 3 x 3 maximum), so a cell takes the maximum of the nearest ring.
    """
    filled = np.where(np.isfinite(height), height, -np.inf).astype(np.float32)
    unknown = ~np.isfinite(height)
    kernel = np.ones((3, 3), np.uint8)
    for _ in range(radius_cells):
        if not unknown.any():
            break
        grown = cv2.dilate(filled, kernel, borderType=cv2.BORDER_CONSTANT, borderValue=-np.inf)
        reached = unknown & np.isfinite(grown)
        filled[reached] = grown[reached]
        unknown &= ~reached
    filled[unknown] = np.nan
    return filled
