"""The controller's cell loops of :mod:`binpick.lateral.kernels` as NumPy, for where they are not compiled.

:mod:`binpick.jit` runs these instead of the loops when numba is not started (one ``binpick plan``).
They do the loops' floating-point operations in the loops' order, so the results are the loops'
to the bit: sums are sequential (``np.cumsum``; NumPy's ``sum`` adds pairwise), and the Gaussian
weights use ``math.exp`` per row as the loops do.  Windows are (rows, cols) float64, rows along -y,
columns along x, NaN unknown, cells ``spacing`` [m] apart; section patches (cells along the jaw
axis, columns across), the same.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["centre_and_pads", "slope_across", "strip_slopes", "section_tops"]


def _axes(window: np.ndarray, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """(x (cols,), y (rows,)) [m] of the window's cells, as the loops compute them."""
    rows, cols = window.shape
    return (np.arange(cols) - (cols - 1) // 2) * spacing, -(np.arange(rows) - (rows - 1) // 2) * spacing


def _sequential_sum(values: np.ndarray) -> float:
    return float(np.cumsum(values)[-1]) if values.size else 0.0


def centre_and_pads(window, spacing, centre_radius, pad_inner, pad_outer, pad_half_y, rim):
    """:func:`binpick.lateral.kernels._centre_and_pads_py`, vectorised."""
    x, y = _axes(window, spacing)
    known = ~np.isnan(window)
    centre = known & (np.hypot(x[None, :], y[:, None]) <= centre_radius)
    pads = known & ((pad_inner <= np.abs(x)) & (np.abs(x) <= pad_outer))[None, :] & (np.abs(y) <= pad_half_y)[:, None]
    below = pads & (window < rim)
    surface = float(np.median(window[centre])) if centre.any() else np.nan
    pad_top = float(window[pads].max()) if pads.any() else -np.inf
    pad_top_below_rim = float(window[below].max()) if below.any() else -np.inf
    return int(known.sum()) / window.size, surface, pad_top, pad_top_below_rim


def slope_across(window, spacing, sigma):
    """:func:`binpick.lateral.kernels._slope_across_py`, vectorised (columns outer, rows inner)."""
    rows = window.shape[0]
    half_r = (rows - 1) // 2
    gy = (window[:-2, :] - window[2:, :]) / (2.0 * spacing)
    w = np.array([math.exp(-0.5 * (-(i - half_r) * spacing / sigma) ** 2) for i in range(1, rows - 1)])
    known = (~np.isnan(gy)).T
    weights = _sequential_sum(np.broadcast_to(w[None, :], known.shape)[known])
    weighted = _sequential_sum((w[:, None] * gy).T[known])
    return weighted / weights if weights > 0 else np.nan


def strip_slopes(window, spacing, strip_half, span):
    """:func:`binpick.lateral.kernels._strip_slopes_py`, vectorised."""
    x, y = _axes(window, spacing)
    columns = np.flatnonzero(np.abs(x[1:-1]) <= span + 1e-12) + 1
    strip = np.abs(y) <= strip_half
    gx = (window[strip][:, columns + 1] - window[strip][:, columns - 1]) / (2.0 * spacing)
    known = ~np.isnan(gx)
    count = known.sum(axis=0)
    column_sum = np.cumsum(np.where(known, gx, 0.0), axis=0)[-1] if gx.shape[0] else np.zeros(len(columns))
    seen = count > 0
    mean = column_sum[seen] / count[seen]
    left, right = mean[x[columns][seen] < 0], mean[x[columns][seen] > 0]
    strip_count = int(count.sum())
    return (
        float(left.max()) if left.size else np.nan,
        float(right.min()) if right.size else np.nan,
        _sequential_sum(column_sum[seen]) / strip_count if strip_count > 0 else np.nan,
    )


def section_tops(patch, spacing, z, lean, pads, palm_axis_half, pad_centre, pad_half, finger_axis_half, palm, finger):
    """:func:`binpick.lateral.kernels._section_tops_py`, vectorised (``palm``, ``finger`` filled)."""
    offset = np.abs(
        (np.arange(patch.shape[0]) - (patch.shape[0] - 1) // 2)[:, None] * spacing - np.maximum(patch - z, 0.0) * lean
    )
    known = ~np.isnan(patch)
    in_finger = np.abs(offset - pad_centre) <= pad_half if pads else offset <= finger_axis_half
    palm[:] = np.where(known & (offset <= palm_axis_half), patch, -np.inf).max(axis=0, initial=-np.inf)
    finger[:] = np.where(known & in_finger, patch, -np.inf).max(axis=0, initial=-np.inf)
