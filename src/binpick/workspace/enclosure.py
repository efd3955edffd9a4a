"""Regions that walls enclose on a height grid: a bin's interior, and a bin standing where a table was fitted.

A region *enclosed* by walls does not reach the edge of the grid (the camera's view) through cells
lower than the walls.  Unknown cells let a region through (the ground just outside a wall lies in
its shadow), so only walls whose tops are seen all round enclose one; one-cell gaps in those tops
are closed first.  Heights are above the fitted plane, (rows, cols) float64 [m], NaN unknown, on
the grid of :class:`~binpick.workspace.heightgrid.HeightGrid`.
"""

from __future__ import annotations

import cv2
import numpy as np

from .basin import MIN_AREA
from .heightgrid import HeightGrid

__all__ = ["MAX_RIM", "interior", "walled_at_look", "touches_edge", "component_touching", "filled"]

MAX_RIM = 0.40
"""[m] the highest wall looked for."""


def interior(grid: HeightGrid, seed: np.ndarray, lowest: float) -> tuple[np.ndarray | None, float]:
    """(the bin's interior (rows, cols) bool, the rim height [m]), or (None, 0.0) without walls.

    The region lower than a threshold that holds ``seed`` (rows, cols) bool reaches the edge of the
    view as long as the threshold is above the walls' rim (it spills over them); the highest
    threshold, from :data:`MAX_RIM` down to ``lowest`` [m], at which it stays enclosed is the rim,
    and the region then is the interior, objects included.
    """
    known = np.isfinite(grid.height)
    heights = np.where(known, grid.height, -np.inf)
    closing = np.ones((3, 3), np.uint8)
    for threshold in np.arange(MAX_RIM, lowest, -grid.cell):
        blocking = cv2.morphologyEx((heights >= threshold).astype(np.uint8), cv2.MORPH_CLOSE, closing) > 0
        region = component_touching(~blocking, seed)
        if not touches_edge(region):
            return region & known, float(threshold + 0.5 * grid.cell)
    return None, 0.0


def walled_at_look(grid: HeightGrid, look: np.ndarray, lowest: float) -> tuple[np.ndarray | None, float]:
    """On a table fit: (the region walls enclose round where the camera looks, ``look`` (u, v) [m],
    its known area [m²]), or (None, 0.0) where none of at least ``MIN_AREA`` is.  A bin standing
    on the fitted plane whose floor hides under its objects has no low basin, but its walls still
    stand all round where the camera looks.  ``lowest`` as for :func:`interior`."""
    row, col = np.floor((np.asarray(look) - grid.origin) / grid.cell).astype(int)
    seed = np.zeros(grid.shape, bool)
    seed[max(row - 4, 0) : max(row + 5, 0), max(col - 4, 0) : max(col + 5, 0)] = True  # a 4.5 cm square
    region, _ = interior(grid, seed, lowest)
    area = 0.0 if region is None else float(region.sum()) * grid.cell**2
    return (region, area) if area >= MIN_AREA else (None, 0.0)


def touches_edge(mask: np.ndarray) -> bool:
    """Whether (rows, cols) bool ``mask`` has a cell on the grid's border."""
    return bool(mask[0].any() or mask[-1].any() or mask[:, 0].any() or mask[:, -1].any())


def filled(mask: np.ndarray) -> np.ndarray:
    """``mask`` with its holes filled: every cell not connected to the grid's edge outside it."""
    count, labels = cv2.connectedComponents((~mask).astype(np.uint8), connectivity=4)
    edge = np.unique(np.concatenate([labels[0], labels[-1], labels[:, 0], labels[:, -1]]))
    return mask | ~np.isin(labels, edge[edge > 0])


def component_touching(mask: np.ndarray, seed: np.ndarray) -> np.ndarray:
    """The union of ``mask``'s connected components that overlap ``seed``."""
    count, labels = cv2.connectedComponents(mask.astype(np.uint8), connectivity=4)
    touched = np.unique(labels[seed & mask])
    return np.isin(labels, touched[touched > 0])
