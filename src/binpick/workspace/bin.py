"""The bin: where the objects are, what the gripper must not hit, what the image should show.

A :class:`Bin` is an open box with a rectangular inner floor.  Its frame ``bin`` has its origin
at the centre of the inner floor, z up (the floor normal, towards the camera), x along the inner
length ``inner_size[0]`` and y along ``inner_size[1]``.  ``T_world_bin`` places it in the world.
Users describe their own bin as a small JSON file (``binpick plan --bin my_bin.json``)::

    {"inner_size": [0.28, 0.18], "wall_height": 0.08, "wall_thickness": 0.01,
     "T_world_bin": [[1,0,0,0.5],[0,1,0,0],[0,0,1,0.0],[0,0,0,1]]}
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import ConfigError, FrameError
from ..geometry import as_transform, invert_transform, transform_points

__all__ = ["Bin"]


@dataclass(frozen=True)
class Bin:
    """An open rectangular bin.

    Attributes
    ----------
    inner_size
        (length_x, width_y) [m] of the inner floor.  Default like the authors' cell, about
        0.28 x 0.18 m.
    wall_height
        Height of the walls above the inner floor [m].
    wall_thickness
        Thickness of the walls [m]; the rim extends this far beyond ``inner_size``.
    T_world_bin
        (4, 4) float64 pose of the ``bin`` frame in the world.
    floor_plane
        (h0, gx, gy): where the objects really rest, as a height h0 + gx x + gy y [m] above the
        bin frame's xy plane at (x, y) [m] in that frame.  Zero for a bin whose frame sits on its
        own floor (the usual case); :meth:`facing_camera` sets it for a plane tilted against the
        floor.  The lateral controller keeps the fingertips above it and the planner centres
        candidates on things that stand out of it.
    """

    inner_size: tuple[float, float] = (0.28, 0.18)
    wall_height: float = 0.08
    wall_thickness: float = 0.01
    T_world_bin: np.ndarray = field(default_factory=lambda: np.eye(4), compare=False)
    floor_plane: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        if len(self.inner_size) != 2 or not all(np.isfinite(v) and v > 0 for v in self.inner_size):
            raise ConfigError(f"inner_size must be two positive lengths [m], got {self.inner_size}")
        if max(self.inner_size) > 5.0:
            raise ConfigError(f"inner_size {self.inner_size} m is implausible for a bin (unit mm?)")
        if not (np.isfinite(self.wall_height) and np.isfinite(self.wall_thickness)):
            raise ConfigError(
                f"wall_height and wall_thickness must be finite, got {self.wall_height}, {self.wall_thickness}"
            )
        if self.wall_height < 0 or self.wall_thickness < 0:
            raise ConfigError("wall_height and wall_thickness must not be negative")
        object.__setattr__(self, "inner_size", tuple(float(v) for v in self.inner_size))
        if len(self.floor_plane) != 3:
            raise ConfigError(f"floor_plane must be (h0, gx, gy), got {self.floor_plane}")
        object.__setattr__(self, "floor_plane", tuple(float(v) for v in self.floor_plane))
        transform = as_transform(self.T_world_bin, "T_world_bin").copy()
        transform.setflags(write=False)
        object.__setattr__(self, "T_world_bin", transform)

    @property
    def half_extents(self) -> np.ndarray:
        """(2,) float64 half of the inner size [m]."""
        return 0.5 * np.asarray(self.inner_size)

    def floor_height(self, x, y):
        """Height [m] of the floor (``floor_plane``) above the bin frame's xy plane at (x, y) [m]
        (scalars or arrays of one shape, in the bin frame)."""
        h0, gx, gy = self.floor_plane
        return h0 + gx * np.asarray(x, dtype=float) + gy * np.asarray(y, dtype=float)

    def facing_camera(self, T_world_cam: np.ndarray, clearance: float = 0.005) -> "Bin":
        """A wall-less bin with this one's footprint on a plane square to the camera's optical axis.

        The paper aligns its task space with the image frame: with a tilted camera, planar grasps
        then approach along the optical axis, and only the lateral controller can bring them square
        to the real floor (its camera-orientation experiment).  The plane's z axis points to the
        camera, its x axis is this bin's x projected onto the plane, and it passes ``clearance`` [m]
        below the lowest corner of the inner floor, so the whole floor lies above it.  No walls:
        the real ones are not square to this plane.  Its ``floor_plane`` is this bin's floor seen
        from the new plane.
        """
        T_world_cam = as_transform(T_world_cam, "T_world_cam")
        z_axis = -T_world_cam[:3, 2]
        x_axis = self.T_world_bin[:3, 0] - np.dot(self.T_world_bin[:3, 0], z_axis) * z_axis
        if np.linalg.norm(x_axis) < 1e-6:
            raise FrameError("the camera looks along the bin's x axis: no plane square to it can be oriented")
        x_axis /= np.linalg.norm(x_axis)
        rotation = np.column_stack([x_axis, np.cross(z_axis, x_axis), z_axis])
        hx, hy = self.half_extents
        corners = transform_points(
            self.T_world_bin, np.array([[sx * hx, sy * hy, 0.0] for sx in (-1, 1) for sy in (-1, 1)])
        )
        centre = self.T_world_bin[:3, 3]
        depth = float(np.min((corners - centre) @ z_axis))
        transform = np.eye(4)
        transform[:3, :3] = rotation
        transform[:3, 3] = centre + (depth - clearance) * z_axis
        # The floor through ``centre`` with normal n, in the new frame: n'.(p - c') = 0 solved for z.
        normal = transform[:3, :3].T @ self.T_world_bin[:3, 2]
        point = transform[:3, :3].T @ (centre - transform[:3, 3])
        gx, gy = -normal[0] / normal[2], -normal[1] / normal[2]
        floor = (float(point[2] - gx * point[0] - gy * point[1]), float(gx), float(gy))
        return Bin(self.inner_size, 0.0, 0.0, transform, floor)

    def contains_in_plane(self, T_world_plane: np.ndarray, x, y, margin: float = 0.0) -> np.ndarray:
        """Bool, the shape of ``x`` and ``y``: which points (x, y, 0) [m] of a plane frame (pose
        ``T_world_plane`` (4, 4)) lie above the inner floor footprint (as :meth:`contains`, for many
        points at once: one 2-D affine map instead of two 3-D transforms)."""
        T_bin_plane = invert_transform(self.T_world_bin) @ np.asarray(T_world_plane, dtype=float)
        x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
        limit = self.half_extents - margin
        local_x = T_bin_plane[0, 0] * x + T_bin_plane[0, 1] * y + T_bin_plane[0, 3]
        local_y = T_bin_plane[1, 0] * x + T_bin_plane[1, 1] * y + T_bin_plane[1, 3]
        return (np.abs(local_x) <= limit[0]) & (np.abs(local_y) <= limit[1])

    def contains(self, points_world: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """Bool (N,): which points (N, 3) [m, world] lie above the inner floor footprint.

        ``margin`` [m] shrinks the footprint (positive) or grows it (negative).  Height is not
        tested: a point above the bin counts as inside.
        """
        local = transform_points(invert_transform(self.T_world_bin), np.asarray(points_world).reshape(-1, 3))
        limit = self.half_extents - margin
        return (np.abs(local[:, 0]) <= limit[0]) & (np.abs(local[:, 1]) <= limit[1])
