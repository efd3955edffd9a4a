"""Where a bin's walls stand, from their tops: the inner size where the floor's edge is hidden.

A camera that looks into a bin obliquely cannot see the floor along the near walls (they shadow
it), nor the foot of any wall behind objects; the floor's extent then falls short of the walls by
up to several centimetres.  The walls' tops stay in view.  Per side of the fitted inner rectangle,
:func:`to_wall_faces` finds, at each 1 cm position along it, the innermost cell at the rim's height
within 10 cm inside to 6 cm outside the side, and moves the side to their median, but only where
the cells between the side and the tops are mostly unknown (a shadow): where they are measured,
the floor rises there (a flared wall), and the side stays at the floor's edge (the conservative
choice, since the planner models walls as vertical).  :func:`without_edge_intruders` cuts a
table's workspace back past what enters the view from its edge; :func:`beyond_view` says which
cells the camera did not see.  Heights [m] above the floor on the fit's grid.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["to_wall_faces", "without_edge_intruders", "beyond_view"]

_INSIDE, _OUTSIDE = 0.10, 0.06  # [m] where a side's wall top is looked for, from the side
_TOP = 0.015  # [m] cells this close to the rim (or up to 3 cm above it) are the wall's top
_SLOT = 0.01  # [m] positions along a side


def to_wall_faces(heights: np.ndarray, origin: np.ndarray, cell: float, rectangle, rim: float):
    """``rectangle`` ((centre u, v), (side, side), angle [deg]) with each side moved to its wall's
    inner face where a shadow hid the floor's edge (see the module docstring)."""
    (cu, cv), (side_a, side_b), angle = rectangle
    theta = math.radians(angle)
    rows, cols = np.indices(heights.shape)
    u, v = origin[0] + (rows + 0.5) * cell - cu, origin[1] + (cols + 0.5) * cell - cv
    along, across = u * math.cos(theta) + v * math.sin(theta), -u * math.sin(theta) + v * math.cos(theta)
    known = np.isfinite(heights)
    top = known & (np.abs(np.nan_to_num(heights, nan=-1.0) - rim - 0.0075) <= _TOP + 0.0075)
    faces = []
    for coordinate, position, half, half_other in ((along, across, 0.5 * side_a, 0.5 * side_b),
                                                   (across, along, 0.5 * side_b, 0.5 * side_a)):  # fmt: skip
        for sign in (1.0, -1.0):
            faces.append(_face(sign * coordinate, position, half, half_other, top, known, cell))
    plus_a, minus_a, plus_b, minus_b = faces
    shift = np.array([0.5 * (plus_a - minus_a), 0.5 * (plus_b - minus_b)])
    centre = np.array([cu, cv]) + shift @ np.array(
        [[math.cos(theta), math.sin(theta)], [-math.sin(theta), math.cos(theta)]]
    )
    return (float(centre[0]), float(centre[1])), (float(plus_a + minus_a), float(plus_b + minus_b)), float(angle)


def _face(coordinate, position, half: float, half_other: float, top, known, cell: float) -> float:
    """The distance [m] from the centre to one side's wall face (``half`` where no shadow hid it)."""
    beside = np.abs(position) < half_other - 0.02
    band = top & beside & (coordinate > half - _INSIDE) & (coordinate < half + _OUTSIDE)
    if not band.any():
        return half
    slots = np.floor(position[band] / _SLOT).astype(np.int64)
    slots -= slots.min()
    innermost = np.full(slots.max() + 1, np.inf)
    np.minimum.at(innermost, slots, coordinate[band])
    seen = np.isfinite(innermost)
    if seen.sum() < 0.3 * (2 * half_other / _SLOT):
        return half
    face = float(np.median(innermost[seen]))  # the cells' centres: a wall's face lies anywhere in its cell
    if face <= half:
        return half  # the tops stand inside the floor's edge: objects at rim height, not the wall
    between = beside & (coordinate > half) & (coordinate < face)
    if between.any() and known[between].mean() >= 0.5:
        return half  # measured all the way: a flared wall rising there, not a shadow
    return face


def without_edge_intruders(heights: np.ndarray, origin: np.ndarray, cell: float, rectangle, raised: float = 0.02):
    """A table's ``rectangle`` cut back so that nothing tall that enters the view from its edge lies
    inside: what stands more than ``raised`` [m] above the table in a region that touches the edge of
    what the camera saw (a robot's fingers, a fixture, a neighbour's box cut by the view) is not on the
    workspace.  Each side moves inwards past such cells on its half, as little as it must."""
    import cv2

    (cu, cv), (side_a, side_b), angle = rectangle
    high = np.nan_to_num(heights, nan=-1.0) > raised
    count, labels = cv2.connectedComponents(high.astype(np.uint8), connectivity=8)
    beyond = beyond_view(np.isfinite(heights))
    beyond = cv2.dilate(beyond.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0  # touching what was not seen
    touching = np.unique(labels[beyond & high])
    intruders = np.isin(labels, touching[touching > 0])
    if not intruders.any():
        return rectangle
    theta = math.radians(angle)
    rows, cols = np.nonzero(intruders)
    u, v = origin[0] + (rows + 0.5) * cell - cu, origin[1] + (cols + 0.5) * cell - cv
    along, across = u * math.cos(theta) + v * math.sin(theta), -u * math.sin(theta) + v * math.cos(theta)
    inside = (np.abs(along) <= 0.5 * side_a) & (np.abs(across) <= 0.5 * side_b)
    limits = [0.5 * side_a, 0.5 * side_a, 0.5 * side_b, 0.5 * side_b]  # +along, -along, +across, -across
    by_along = np.abs(along) / (0.5 * side_a) >= np.abs(across) / (0.5 * side_b)  # nearer an end than a flank
    for index, coordinate, mine in (
        (0, along, by_along & (along > 0)),
        (1, -along, by_along & (along <= 0)),
        (2, across, ~by_along & (across > 0)),
        (3, -across, ~by_along & (across <= 0)),
    ):
        hit = inside & mine
        if hit.any():
            limits[index] = min(limits[index], float(np.min(coordinate[hit])) - cell)
    side_a, side_b = max(limits[0] + limits[1], cell), max(limits[2] + limits[3], cell)
    shift = np.array([0.5 * (limits[0] - limits[1]), 0.5 * (limits[2] - limits[3])])
    centre = np.array([cu, cv]) + shift @ np.array(
        [[math.cos(theta), math.sin(theta)], [-math.sin(theta), math.cos(theta)]]
    )
    return (float(centre[0]), float(centre[1])), (float(side_a), float(side_b)), float(angle)


def beyond_view(known: np.ndarray) -> np.ndarray:
    """Cells outside what the camera saw: the grid's border and the unknown cells connected to it."""
    import cv2

    count, labels = cv2.connectedComponents((~known).astype(np.uint8), connectivity=4)
    edge = np.unique(np.concatenate([labels[0], labels[-1], labels[:, 0], labels[:, -1]]))
    beyond = np.isin(labels, edge[edge > 0]) & ~known
    beyond[[0, -1], :] = beyond[:, [0, -1]] = True
    return beyond
