"""The gripper against the bin's walls, from the bin's geometry rather than from the image.

The collision intervals (:mod:`binpick.lateral.controller`) test the gripper against the heights
of the orthographic image at the height where the approach is predicted to stop.  Two ways a long
palm still came down on a wall in a cell written by others (issue 32): the prediction had a finger
stop on an object's edge, the finger slid past the rounded object and the palm went on 2-5 cm over
the wall; and a tilt at the edge of its interval left the palm's corner 7-12 mm below the wall top
between the cells the image test samples.  This check needs neither: it samples the palm and both
fingers of the tilted grasp as solid boxes and asks that every point over the walls (outside the
bin's inner footprint) be above the wall top, with the TCP at the commanded height, the lowest the
approach can reach; and (``LateralConfig.swept_wall_check``) every point that ends inside to have
come in above the wall top where its straight, tilted path in crosses the footprint's edge.

Frames: the grasp frame of :mod:`binpick.geometry` (jaws along x, palm towards +z, TCP between
the fingertips), placed at (x, y, z, a, b, c) in the orthographic image's plane frame, which the
planner lays on the bin's frame (``OrthoSpec.for_bin``).  Lengths [m], angles [rad].
"""

from __future__ import annotations

import math

import numpy as np

from ..geometry import Pose, invert_transform
from ..gripper import Gripper
from ..workspace import Bin
from .config import LateralConfig, Rejection

__all__ = ["gripper_box_points", "lowest_tcp_over_walls", "clear_of_walls"]

_NEVER = 10.0
"""[m] the distance of a path that does not leave the footprint (a point then stays inside)."""
_PAST_EDGE = 1e-6
"""[m] how far past the footprint's edge a path's exit is tested (the edge itself counts as inside)."""
_SAMPLES = 7
"""Points per box side: 7 x 7 x 3 per box, about 1 cm apart along a 6 cm palm."""


def _box(x_range, y_range, z_range) -> np.ndarray:
    """(N, 3) points filling the box x_range x y_range x z_range (pairs [m])."""
    axes = [np.linspace(*x_range, _SAMPLES), np.linspace(*y_range, _SAMPLES), np.linspace(*z_range, 3)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)


def gripper_box_points(gripper: Gripper, width: float) -> np.ndarray:
    """(N, 3) float64 points [m] of the grasp frame that fill the palm and the two fingers at
    opening ``width`` [m] (the collision model of :class:`~binpick.gripper.Gripper`)."""
    g = gripper
    palm = _box(
        (-g.palm_half_length, g.palm_half_length),
        (-g.palm_half_depth, g.palm_half_depth),
        (g.finger_length, g.considered_height),
    )
    inner, outer, half = 0.5 * width, 0.5 * width + g.finger_thickness, 0.5 * g.finger_width
    fingers = [_box(sorted((s * inner, s * outer)), (-half, half), (0.0, g.finger_length)) for s in (1.0, -1.0)]
    return np.concatenate([palm, *fingers])


def lowest_tcp_over_walls(
    points: np.ndarray, bin: Bin, T_world_plane: np.ndarray, x: float, y: float, a: float, b: float, c: float,
    margin: float, swept: bool = False,
) -> float:  # fmt: skip
    """The lowest TCP height [m, plane frame] at which every point of ``points`` (N, 3) [m, grasp
    frame] of the grasp (x, y, a, b, c) that lies over the walls (outside the inner footprint) is
    ``margin`` above the wall top; -inf when none lies over the walls or the bin has none.

    ``swept``: also every point on its way in.  The approach runs along the grasp's z axis, so a
    tilted grasp's point that ends inside the footprint came in over the wall top where its path
    leaves the footprint (a straight line leaves a rectangle once); it must be above the wall top
    there, not only at the end."""
    if bin.wall_height <= 0:
        return -math.inf
    rotation = Pose(0.0, 0.0, 0.0, a, b, c).to_matrix()[:3, :3]
    rotated = points @ rotation.T
    px, py, pz = x + rotated[:, 0], y + rotated[:, 1], rotated[:, 2]
    if swept:
        back = _distance_out(bin, T_world_plane, px, py, rotation[:2, 2])  # along the approach, backwards
        px, py, pz = px + back * rotation[0, 2], py + back * rotation[1, 2], pz + back * rotation[2, 2]
    outside = ~bin.contains_in_plane(T_world_plane, px, py)
    if not outside.any():
        return -math.inf
    wall_top = bin.floor_height(px[outside], py[outside]) + bin.wall_height + margin
    return float(np.max(wall_top - pz[outside]))


def _distance_out(bin: Bin, T_world_plane: np.ndarray, px: np.ndarray, py: np.ndarray, direction) -> np.ndarray:
    """(N,) [m] how far each point (px, py) [m, plane frame] moves along the 3-D unit vector whose
    plane components are ``direction`` (2,) before it leaves the bin's inner footprint (0 outside
    it; a large finite distance where it never does, e.g. moving straight up)."""
    T_bin_plane = invert_transform(bin.T_world_bin) @ np.asarray(T_world_plane, dtype=float)
    local = T_bin_plane[:2, :2] @ np.stack([px, py]) + T_bin_plane[:2, 3:4]
    step = T_bin_plane[:2, :2] @ np.asarray(direction, dtype=float)
    distance = np.full(px.shape, _NEVER)
    for axis in (0, 1):
        if abs(step[axis]) > 1e-9:
            to_edge = (math.copysign(bin.half_extents[axis], step[axis]) - local[axis]) / step[axis]
            distance = np.minimum(distance, to_edge)
    inside = bin.contains_in_plane(T_world_plane, px, py)
    # Just past the edge (the footprint holds its edge); a point already outside is tested where it is.
    return np.where(inside, np.minimum(distance + _PAST_EDGE, _NEVER), 0.0)


def clear_of_walls(
    points: np.ndarray, bin: Bin, T_world_plane: np.ndarray, grasp: tuple, z: float, surface: float | None,
    config: LateralConfig,
) -> tuple[float, Rejection | None]:  # fmt: skip
    """(TCP height, rejection or None) for the grasp ``(x, y, a, b, c)`` planned at ``z`` [m]: the
    TCP raised until the gripper ``points`` (N, 3) clear the walls by ``collision_margin``; with
    the grasp point's ``surface`` height given [m], ``wall_collision`` when that leaves less than
    ``min_grasp_depth`` below it."""
    lowest = lowest_tcp_over_walls(points, bin, T_world_plane, *grasp, config.collision_margin, config.swept_wall_check)
    if lowest <= z:
        return z, None
    if surface is not None and surface - lowest < config.min_grasp_depth:
        return lowest, Rejection.WALL_COLLISION
    return lowest, None
