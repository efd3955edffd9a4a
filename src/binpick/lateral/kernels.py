"""The controller's inner loops, kernels of :mod:`binpick.jit`, and their pure-Python originals.

Each ``*_py`` function is the readable definition; numba compiles it unchanged on first use
(``cache=True``, so the compilation is paid once per install, not per process), or it runs as it is
where numba is missing or a process plans once.  The tests run both versions on the same inputs
(``tests/test_lateral_properties.py``), so the interpreted kernels stay right.
Array conventions: section patches and gradient windows are float64, NaN for unknown heights;
lengths in metres, angles in radians (see ``docs/controller.md`` for the geometry).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .. import jit
from .vectorised import centre_and_pads, section_tops, slope_across, strip_slopes

__all__ = [
    "first_contact_angle",
    "window_statistics",
    "WindowStatistics",
    "median_slopes",
    "rectangle_corners",
    "section_limits",
]


def _point_contact_py(r_x: float, r_z: float, near: float, far: float, half: float) -> float:
    """alpha at which the point (r_x, r_z) enters the tilting rectangle; -inf if it never does."""
    length = math.hypot(r_x, r_z)
    if length < near or length > math.hypot(far, half):
        return -math.inf
    phi = math.atan2(r_z, r_x)
    if length <= math.hypot(near, half):  # through the bottom edge
        return phi + math.acos(min(near / max(length, 1e-12), 1.0))
    return phi + math.asin(min(half / length, 1.0))  # through the side edge


def _contact_py(x_near: float, x_far: float, r_z: float, near: float, far: float, half: float) -> float:
    alpha = max(_point_contact(x_near, r_z, near, far, half), _point_contact(x_far, r_z, near, far, half))
    for along in (near, far):
        rho = math.hypot(along, half)
        delta = math.atan2(half, along)  # the corner's angle from the gripper axis
        if abs(r_z) <= rho:  # the corner meets the cell's top ...
            corner_x = math.sqrt(max(rho * rho - r_z * r_z, 0.0))
            if x_near <= corner_x <= x_far:
                alpha = max(alpha, delta + math.asin(max(min(r_z / rho, 1.0), -1.0)))
        if x_near < rho and math.sqrt(max(rho * rho - x_near * x_near, 0.0)) <= r_z:  # ... or its face
            alpha = max(alpha, delta + math.acos(min(x_near / rho, 1.0)))
    return alpha


def _contacts_py(x_near, x_far, r_z, near, far, half, out):
    for i in range(x_near.shape[0]):
        out[i] = _contact(x_near[i], x_far[i], r_z[i], near, far, half)


def _section_tops_py(
    patch, spacing, z, lean, pads, palm_axis_half, pad_centre, pad_half, finger_axis_half, palm, finger
):
    """Per column of a section ``patch``: the highest known cell under the palm into ``palm`` and
    under the finger (its pads when ``pads``) into ``finger`` [m] (-inf where none)."""
    cells, columns = patch.shape
    axis_half = (cells - 1) // 2
    for j in range(columns):
        palm[j] = -math.inf
        finger[j] = -math.inf
        for i in range(cells):
            h = patch[i, j]
            if not (h == h):  # NaN: unknown, no constraint
                continue
            offset = abs((i - axis_half) * spacing - max(h - z, 0.0) * lean)
            if offset <= palm_axis_half and h > palm[j]:
                palm[j] = h
            in_finger = abs(offset - pad_centre) <= pad_half if pads else offset <= finger_axis_half
            if in_finger and h > finger[j]:
                finger[j] = h


def _section_angles_py(palm, finger, spacing, z, enclosed, finger_length, considered_height, finger_half, palm_half):
    """(alpha_min on the + side, on the - side) of a section from its columns' tops (see
    :func:`_section_tops_py`)."""
    columns = palm.shape[0]
    column_half = (columns - 1) // 2
    plus = -math.inf
    minus = -math.inf
    for j in range(columns):
        centre = (j - column_half) * spacing
        far_edge = abs(centre) + 0.5 * spacing
        alpha = -math.inf
        if finger[j] > -math.inf and far_edge > enclosed:
            near_edge = max(abs(centre) - 0.5 * spacing, enclosed)
            alpha = _contact(near_edge, far_edge, finger[j] - z, 0.0, finger_length, finger_half)
        if palm[j] > -math.inf:
            near_edge = max(abs(centre) - 0.5 * spacing, 0.0)
            alpha = max(alpha, _contact(near_edge, far_edge, palm[j] - z, finger_length, considered_height, palm_half))
        if centre >= 0.0 and alpha > plus:  # the centre column belongs to both sides
            plus = alpha
        if centre <= 0.0 and alpha > minus:
            minus = alpha
    return plus, minus


def _section_limits_py(
    patch,
    spacing,
    z,
    lean,
    pads,
    palm_axis_half,
    pad_centre,
    pad_half,
    finger_axis_half,
    enclosed,
    finger_length,
    considered_height,
    finger_half,
    palm_half,
):
    """(alpha_min on the + side, on the - side) of one section; see LateralController._interval."""
    palm = np.empty(patch.shape[1])
    finger = np.empty(patch.shape[1])
    _section_tops(patch, spacing, z, lean, pads, palm_axis_half, pad_centre, pad_half, finger_axis_half, palm, finger)
    return _section_angles(palm, finger, spacing, z, enclosed, finger_length, considered_height, finger_half, palm_half)


_JIT = dict(cache=True, nogil=True, fastmath=False)
_point_contact = jit.kernel(_point_contact_py, **_JIT)
_contact = jit.kernel(_contact_py, **_JIT)
_contacts = jit.kernel(_contacts_py, **_JIT)
_section_tops = jit.kernel(_section_tops_py, section_tops, **_JIT)
_section_angles = jit.kernel(_section_angles_py, **_JIT)
_section_limits = jit.kernel(_section_limits_py, **_JIT)


def first_contact_angle(x_near, x_far, r_z, near: float, far: float, half: float) -> np.ndarray:
    """alpha_min (N,) [rad] of cells against one rectangle of the gripper outline.

    Parameters
    ----------
    x_near, x_far, r_z
        (N,) each: cell i is the column of material [x_near, x_far] x (-inf, r_z] in the section
        plane, x measured from the grasp axis on the side the gripper tilts towards, z from the
        TCP [m].  Requires 0 <= x_near <= x_far.
    near, far, half
        The rectangle [near, far] (along the grasp axis, from the TCP towards the palm) x
        [-half, half] (across) [m].

    Returns
    -------
    The largest angle between the gripper axis and the horizontal (on the cells' side) at which
    the rectangle, tilted towards the cell about the TCP, touches it: the gripper is clear of the
    cell for every larger angle.  -inf where it never touches.  Contacts are vertex-edge events:
    the cell's top corners against the rectangle's edges (bottom edge: phi + acos(near / L); side
    edge: phi + asin(half / L)), and the rectangle's outer corners (at distance rho and angle
    delta from the axis) against the cell's top (delta + asin(r_z / rho)) and its near face
    (delta + acos(x_near / rho)).
    """
    x_near, x_far, r_z = (np.ascontiguousarray(np.atleast_1d(v), dtype=np.float64) for v in (x_near, x_far, r_z))
    out = np.empty(x_near.shape[0])
    _contacts(x_near, x_far, r_z, float(near), float(far), float(half), out)
    return out


def _centre_and_pads_py(window, spacing, centre_radius, pad_inner, pad_outer, pad_half_y, rim):
    """(known fraction, median height in the centre disc (NaN if none), highest height under the
    finger pads (-inf if none), the same over pad cells lower than ``rim`` (-inf if none))."""
    rows, cols = window.shape
    half_r = (rows - 1) // 2
    half_c = (cols - 1) // 2
    known = 0
    centre_values = np.empty(rows * cols)
    centre_count = 0
    pad_top = -np.inf
    pad_top_below_rim = -np.inf
    for j in range(cols):
        xj = (j - half_c) * spacing
        for i in range(rows):
            yi = -(i - half_r) * spacing
            h = window[i, j]
            if not (h == h):  # NaN: unknown
                continue
            known += 1
            if math.hypot(xj, yi) <= centre_radius:
                centre_values[centre_count] = h
                centre_count += 1
            if pad_inner <= abs(xj) <= pad_outer and abs(yi) <= pad_half_y:
                pad_top = max(pad_top, h)
                if h < rim:
                    pad_top_below_rim = max(pad_top_below_rim, h)
    surface = np.median(centre_values[:centre_count]) if centre_count > 0 else np.nan
    return known / (rows * cols), surface, pad_top, pad_top_below_rim


def _slope_across_py(window, spacing, sigma):
    """Gaussian-weighted (sigma [m] across the jaws) mean d s/d y of the window; NaN if none known."""
    rows, cols = window.shape
    half_r = (rows - 1) // 2
    weighted = 0.0
    weights = 0.0
    for j in range(cols):
        for i in range(1, rows - 1):
            gy = (window[i - 1, j] - window[i + 1, j]) / (2.0 * spacing)
            if gy == gy:
                w = math.exp(-0.5 * (-(i - half_r) * spacing / sigma) ** 2)
                weighted += w * gy
                weights += w
    return weighted / weights if weights > 0 else np.nan


def _strip_slopes_py(window, spacing, strip_half, span):
    """(max over x < 0 and min over x > 0 of the row-averaged d s/d x over the jaw strip
    |y| <= ``strip_half``, |x| <= ``span``, and its mean over the strip); NaN where none is known."""
    rows, cols = window.shape
    half_r = (rows - 1) // 2
    half_c = (cols - 1) // 2
    strip_sum = 0.0
    strip_count = 0
    left_max = -np.inf
    right_min = np.inf
    for j in range(1, cols - 1):
        xj = (j - half_c) * spacing
        if abs(xj) > span + 1e-12:
            continue
        column_sum = 0.0
        column_count = 0
        for i in range(rows):
            if abs(-(i - half_r) * spacing) > strip_half:
                continue
            gx = (window[i, j + 1] - window[i, j - 1]) / (2.0 * spacing)
            if gx == gx:
                column_sum += gx
                column_count += 1
        if column_count > 0:
            strip_sum += column_sum
            strip_count += column_count
            mean = column_sum / column_count
            if xj < 0:
                left_max = max(left_max, mean)
            if xj > 0:
                right_min = min(right_min, mean)
    return (
        left_max if left_max > -np.inf else np.nan,
        right_min if right_min < np.inf else np.nan,
        strip_sum / strip_count if strip_count > 0 else np.nan,
    )


def _window_statistics_py(
    window, spacing, centre_radius, pad_inner, pad_outer, pad_half_y, sigma, strip_half, span, rim
):
    """The eight fields of :class:`WindowStatistics` for a gradient window s' (rows along -y,
    columns along x; NaN unknown).  Gradients are central differences, NaN where a neighbour is
    unknown."""
    known, surface, pad_top, pad_top_below_rim = _centre_and_pads(
        window, spacing, centre_radius, pad_inner, pad_outer, pad_half_y, rim
    )
    slope_y = _slope_across(window, spacing, sigma)
    left_max, right_min, slope_x = _strip_slopes(window, spacing, strip_half, span)
    return known, surface, pad_top, pad_top_below_rim, slope_y, left_max, right_min, slope_x


_centre_and_pads = jit.kernel(_centre_and_pads_py, centre_and_pads, **_JIT)
_slope_across = jit.kernel(_slope_across_py, slope_across, **_JIT)
_strip_slopes = jit.kernel(_strip_slopes_py, strip_slopes, **_JIT)
_window_statistics = jit.kernel(_window_statistics_py, **_JIT)


def median_slopes(
    window: np.ndarray, spacing: float, across_half: float, strip_half: float, span: float
) -> tuple[float, float]:
    """(median d s/d y within ``across_half`` of the jaw axis, median d s/d x over the jaw strip
    |y| <= ``strip_half``, |x| <= ``span``) of the gradient window (rows along -y, NaN unknown),
    central differences [m/m]; NaN where no gradient is known."""
    rows, cols = window.shape
    x = (np.arange(cols) - (cols - 1) // 2) * spacing
    y = -(np.arange(rows) - (rows - 1) // 2) * spacing
    gy = (window[:-2, :] - window[2:, :]) / (2.0 * spacing)  # rows 1 .. rows-2
    gy = gy[np.abs(y[1:-1]) <= across_half]
    gx = (window[:, 2:] - window[:, :-2]) / (2.0 * spacing)  # columns 1 .. cols-2
    gx = gx[np.abs(y) <= strip_half][:, np.abs(x[1:-1]) <= span + 1e-12]
    return tuple(float(np.nanmedian(g)) if np.isfinite(g).any() else float("nan") for g in (gy, gx))


def rectangle_corners(x, y, a, along: float, across: float) -> tuple[np.ndarray, np.ndarray]:
    """Plane coordinates of the corners (+-along, +-across) [m], in the grasp frame (jaw axis at
    angle a [rad]), of rectangles centred on grasps (x, y) [m]: x and y arrays (4, *shape), where
    ``shape`` is that of x, y, a broadcast together."""
    x, y, a = np.broadcast_arrays(np.asarray(x, float), np.asarray(y, float), np.asarray(a, float))
    signs = (4,) + (1,) * x.ndim
    u = np.array([along, along, -along, -along]).reshape(signs)
    v = np.array([across, -across, across, -across]).reshape(signs)
    ca, sa = np.cos(a), np.sin(a)
    return x + ca * u - sa * v, y + sa * u + ca * v


class WindowStatistics(NamedTuple):
    """What one pass over a gradient window measures (see :func:`window_statistics`)."""

    known_fraction: float
    """Share of the window's cells with a measured height."""
    surface: float
    """Median height in the centre disc [m] (NaN if none known)."""
    pad_top: float
    """Highest height under the finger pads [m] (-inf if none known)."""
    pad_top_below_rim: float
    """The same over pad cells lower than the rim [m] (-inf if none)."""
    slope_y: float
    """Gaussian-weighted mean d s / d y [m/m] (NaN if none known)."""
    left_max: float
    """Max over x < 0 of the jaw strip's row-averaged d s / d x [m/m] (NaN if none)."""
    right_min: float
    """Min over x > 0 of the same [m/m] (NaN if none)."""
    slope_x: float
    """Mean d s / d x over the jaw strip [m/m] (NaN if none)."""


def window_statistics(
    window: np.ndarray,
    spacing: float,
    centre_radius: float,
    pad_inner: float,
    pad_outer: float,
    pad_half_y: float,
    sigma: float,
    strip_half: float,
    span: float,
    rim: float,
) -> WindowStatistics:
    """:class:`WindowStatistics` of a gradient window (rows along -y, columns along x, float64, NaN
    unknown; cells ``spacing`` [m] apart), computed by the compiled kernel."""
    return WindowStatistics(
        *_window_statistics(
            window, spacing, centre_radius, pad_inner, pad_outer, pad_half_y, sigma, strip_half, span, rim
        )
    )


def section_limits(*args) -> tuple[float, float]:
    """(alpha_min on the + side, on the - side) [rad] of one section; arguments as ``_section_limits_py``."""
    return _section_limits(*args)
