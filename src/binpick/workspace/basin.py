"""An area walled all round inside a fitted table: a bin standing on the plane that was fitted.

A bin on the ground or on a table puts its inner floor a centimetre or so above the plane it
stands on (its bottom).  Where the larger plane is the one fitted, the highest point per cell puts
the ground's noise and the bin's floor into one band, no floor region is enclosed by walls, and the
fit comes out a table.  The bin's walls still stand all round its floor: on the table's height grid,
the cells lower than :data:`LOW` that the walls enclose (they do not reach the grid's edge) are a
*basin*.  :func:`largest_basin` finds it; :func:`binpick.workspace.fit.fit_workspace` fits again on
it, and a table fit that keeps one is refused (:func:`binpick.workspace.quality.doubts`).
"""

from __future__ import annotations

import cv2
import numpy as np

__all__ = ["LOW", "MIN_AREA", "largest_basin", "grown"]

LOW = 0.03
"""[m] cells lower than this above the table may be a bin's floor (its bottom and noise included)."""
MIN_AREA = 0.01
"""[m²] the smallest basin that counts: the known cells of a 10 x 10 cm floor (a pile of objects on
a table leaves smaller holes)."""


def largest_basin(heights: np.ndarray, cell: float) -> tuple[np.ndarray | None, float]:
    """(the largest basin (rows, cols) bool, its known area [m²]), or (None, 0.0) without one.

    ``heights`` (rows, cols) float [m] above the fitted plane, NaN unknown; ``cell`` its side [m].
    Unknown cells count as low (a wall's shadow on the floor beside it), so only walls whose tops
    are seen all round enclose a basin; one-cell gaps in those tops are closed first."""
    known = np.isfinite(heights)
    high = np.where(known, heights, -np.inf) >= LOW
    closed = cv2.morphologyEx(high.astype(np.uint8), cv2.MORPH_CLOSE, np.ones((3, 3), np.uint8)) > 0
    count, labels = cv2.connectedComponents((~closed).astype(np.uint8), connectivity=4)
    edge = np.unique(np.concatenate([labels[0], labels[-1], labels[:, 0], labels[:, -1]]))
    areas = np.bincount(labels[known], minlength=count).astype(float) * cell**2
    areas[0] = 0.0  # the high cells
    areas[edge] = 0.0  # what reaches the edge of the view is not enclosed
    best = int(np.argmax(areas))
    if areas[best] < MIN_AREA:
        return None, 0.0
    return labels == best, float(areas[best])


def grown(basin: np.ndarray, cell: float, margin: float = 0.06) -> np.ndarray:
    """(rows, cols) bool: ``basin`` grown by ``margin`` [m] (its walls and a band beyond them)."""
    radius = max(1, round(margin / cell))
    disc = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * radius + 1, 2 * radius + 1))
    return cv2.dilate(basin.astype(np.uint8), disc) > 0
