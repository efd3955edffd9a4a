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

from .geometry import as_transform, invert_transform, transform_points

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
    """

    inner_size: tuple[float, float] = (0.28, 0.18)
    wall_height: float = 0.08
    wall_thickness: float = 0.01
    T_world_bin: np.ndarray = field(default_factory=lambda: np.eye(4), compare=False)

    def __post_init__(self) -> None:
        if len(self.inner_size) != 2 or min(self.inner_size) <= 0:
            raise ValueError(f"inner_size must be two positive lengths [m], got {self.inner_size}")
        if max(self.inner_size) > 5.0:
            raise ValueError(f"inner_size {self.inner_size} m is implausible for a bin (unit mm?)")
        if self.wall_height < 0 or self.wall_thickness < 0:
            raise ValueError("wall_height and wall_thickness must not be negative")
        object.__setattr__(self, "inner_size", tuple(float(v) for v in self.inner_size))
        transform = as_transform(self.T_world_bin, "T_world_bin").copy()
        transform.setflags(write=False)
        object.__setattr__(self, "T_world_bin", transform)

    @property
    def half_extents(self) -> np.ndarray:
        """(2,) float64 half of the inner size [m]."""
        return 0.5 * np.asarray(self.inner_size)

    def contains(self, points_world: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """Bool (N,): which points (N, 3) [m, world] lie above the inner floor footprint.

        ``margin`` [m] shrinks the footprint (positive) or grows it (negative).  Height is not
        tested: a point above the bin counts as inside.
        """
        local = transform_points(invert_transform(self.T_world_bin), np.asarray(points_world).reshape(-1, 3))
        limit = self.half_extents - margin
        return (np.abs(local[:, 0]) <= limit[0]) & (np.abs(local[:, 1]) <= limit[1])
