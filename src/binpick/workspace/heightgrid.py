"""Points' heights above a plane, binned on a square grid in that plane's coordinates.

:func:`binpick.workspace.fit.fit_workspace` decides the bin on each cell's highest point (a wall
with gaps in what the camera saw still stands); the bin's written wall height is taken from each
cell's median point, which does not ride on the sensor's noise as a maximum of several noisy points
does (docs/experiments.md, "The written wall height from per-cell medians").
"""

from __future__ import annotations

import numpy as np

__all__ = ["HeightGrid"]


class HeightGrid:
    """The points' heights above the floor binned on a grid of ``cell`` [m] in plane coordinates
    (u, v): ``height`` (rows, cols) float64 [m], the highest point per cell (NaN: no point)."""

    def __init__(self, uv: np.ndarray, heights: np.ndarray, cell: float):
        """``uv`` (N, 2) float64 [m] the points in plane coordinates, ``heights`` (N,) float64 [m]."""
        self.origin = uv.min(axis=0)
        self.cell = cell
        index = np.floor((uv - self.origin) / cell).astype(np.int64)
        self.shape = tuple(index.max(axis=0) + 1)
        flat = index[:, 0] * self.shape[1] + index[:, 1]
        self.cell_of_point = flat
        """(N,) flat cell index of each point."""
        self._point_height = heights
        top = np.full(self.shape[0] * self.shape[1], -np.inf)
        np.maximum.at(top, flat, heights)
        self.height = np.where(np.isfinite(top), top, np.nan).reshape(self.shape)

    def median_height(self) -> np.ndarray:
        """(rows, cols) float64 [m]: each cell's median point height (the lower of the two middle
        points in a cell of an even count; NaN: no point)."""
        order = np.lexsort((self._point_height, self.cell_of_point))
        cells, counts = np.unique(self.cell_of_point[order], return_counts=True)
        first = np.concatenate([[0], np.cumsum(counts)[:-1]])
        median = np.full(self.shape[0] * self.shape[1], np.nan)
        median[cells] = self._point_height[order][first + (counts - 1) // 2]
        return median.reshape(self.shape)

    def inside(self, rectangle) -> np.ndarray:
        """(rows, cols) bool: the cells whose centre lies inside ``rectangle`` ((centre u, v),
        (side along angle, side across) [m], angle [deg] to the u axis)."""
        (cu, cv), (side_a, side_b), angle = rectangle
        theta = np.deg2rad(angle)
        rows, cols = np.indices(self.shape)
        u = self.origin[0] + (rows + 0.5) * self.cell - cu
        v = self.origin[1] + (cols + 0.5) * self.cell - cv
        along, across = u * np.cos(theta) + v * np.sin(theta), -u * np.sin(theta) + v * np.cos(theta)
        return (np.abs(along) <= 0.5 * side_a) & (np.abs(across) <= 0.5 * side_b)
