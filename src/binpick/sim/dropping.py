"""Which objects a scene drops into its bin, and where: scenes sized to their bin.

:func:`fitting` keeps the objects that fit the bin's floor and, together, its volume;
:func:`drop_poses` places them in layers above the floor (long ones lying flat).
"""

from __future__ import annotations

import math

import numpy as np

from ..geometry import quaternion_from_matrix
from .objects import ObjectSpec

__all__ = ["fitting", "drop_poses", "LONG_OBJECT", "TABLE_LAYER"]


LONG_OBJECT = 1.0
"""An object longer than this share of the bin's shorter inner side is dropped lying flat, its
thinnest side vertical and its longest along the bin's longer side: dropped on end or across, it
bridged the walls or toppled over them.  (Every procedural object is shorter than every bin the
benchmark and the training draw: their scenes are as before.)"""


def _lying_flat(spec: ObjectSpec, quaternion: np.ndarray, bin) -> np.ndarray:
    """(4,) w, x, y, z: ``spec`` turned so that its thinnest box side is vertical and its longest
    along the bin's longer side, one way or the other as the random ``quaternion``'s sign says."""
    order = np.argsort(spec.extents)  # thinnest, middle, longest body axis
    to_world = np.zeros((3, 3))
    to_world[:, order[2]] = (1.0, 0.0, 0.0)  # longest along world x, middle along y, thinnest up
    to_world[:, order[1]] = (0.0, 1.0, 0.0)
    to_world[:, order[0]] = (0.0, 0.0, 1.0)
    if np.linalg.det(to_world) < 0:  # a reflection: turn the middle axis round
        to_world[:, order[1]] *= -1.0
    long_side = bin.T_world_bin[:3, 0] if bin.inner_size[0] >= bin.inner_size[1] else bin.T_world_bin[:3, 1]
    yaw = math.atan2(long_side[1], long_side[0]) + (math.pi if quaternion[1] < 0 else 0.0)
    turn = np.array([[math.cos(yaw), -math.sin(yaw), 0.0], [math.sin(yaw), math.cos(yaw), 0.0], [0.0, 0.0, 1.0]])
    return quaternion_from_matrix(turn @ to_world)


TABLE_LAYER = 0.1
"""[m] The height a table (a bin without walls) is filled up to, for :func:`fitting`."""


def fitting(specs: list[ObjectSpec], bin) -> list[ObjectSpec]:
    """The objects of ``specs`` that are dropped into ``bin``, in their order: each must fit the
    inner floor lying flat (its middle side within the floor's shorter side, its longest within the
    floor's diagonal), and together their boxes
    (:attr:`ObjectSpec.extents`) hold at most the bin's volume up to the wall top (a table's up
    to :data:`TABLE_LAYER`); the rest are not dropped (``SceneState.not_dropped`` says how many)."""
    floor = sorted(bin.inner_size)
    capacity = float(np.prod(bin.inner_size)) * (bin.wall_height if bin.wall_height > 0 else TABLE_LAYER)
    kept, volume = [], 0.0
    for spec in specs:
        extents = np.sort(spec.extents)
        flat = extents[1] <= floor[0] and extents[2] <= math.hypot(*floor)
        if not flat or volume + float(np.prod(extents)) > capacity:
            continue
        kept.append(spec)
        volume += float(np.prod(extents))
    return kept


def drop_poses(specs: list[ObjectSpec], bin, rng: np.random.Generator) -> list[tuple[np.ndarray, np.ndarray]]:
    """(position (3,) [m], quaternion (4,) w, x, y, z) in the world of each of ``specs``: random
    positions in layers above ``bin``'s floor, far enough apart not to start interpenetrating."""
    centre = bin.T_world_bin[:3, 3]
    half = bin.half_extents
    poses, placed = [], []
    height = 0.02
    for spec in specs:
        radius = spec.radius
        limit = np.maximum(half - radius, 0.005)
        for _ in range(50):
            xy = rng.uniform(-limit, limit)
            if all(np.linalg.norm(xy - p[:2]) > radius + r or abs(height - p[2]) > radius + r for p, r in placed):
                break
        else:
            height += 2 * radius + 0.01
            xy = rng.uniform(-limit, limit)
        position = np.array([xy[0], xy[1], height + radius]) + centre
        if any(np.linalg.norm(position - (p + centre)) < radius + r for p, r in placed):
            height += 2 * radius + 0.01
            position[2] = centre[2] + height + radius
        placed.append((position - centre, radius))
        quaternion = rng.normal(size=4)
        quaternion /= np.linalg.norm(quaternion)
        if float(spec.extents.max()) > LONG_OBJECT * min(bin.inner_size):
            quaternion = _lying_flat(spec, quaternion, bin)
        poses.append((position, quaternion))
    return poses
