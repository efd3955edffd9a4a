"""The tilted fingertips against the floor: where their corners are, and a tilt that keeps them above it.

A tilt lowers one fingertip's corners below the TCP (by up to the pad's reach times sin c): near
the floor the approach would stop on it before the other finger is deep enough
(``LateralConfig.fingertip_floor_check``).  Frames as in :mod:`binpick.lateral.walls`: the grasp
frame placed at (x, y, z, a, b, c) in the orthographic image's plane frame; lengths [m], angles [rad].
"""

from __future__ import annotations

import math

import numpy as np

from ..gripper import Gripper
from ..workspace import Bin
from .config import LateralConfig, Rejection

__all__ = ["fingertip_corners", "lowest_tcp_over_floor", "fingertips_clear"]


def fingertip_corners(gripper: Gripper, x: float, y: float, a: float, b: float, c: float, width: float):
    """The eight corners of the two fingertips (z = 0 in the grasp frame) of the grasp (x, y, a,
    b, c) [m, rad] at opening ``width`` [m]: plane coordinates xs, ys (8,) [m] and their heights
    dz (8,) [m] relative to the TCP (the orientation Rz(a) Rx(b) Ry(c) of ``binpick.geometry``)."""
    g = gripper
    inner, outer, half = 0.5 * width, 0.5 * width + g.finger_thickness, 0.5 * g.finger_width
    px = np.array([inner, outer, -inner, -outer] * 2)
    py = np.repeat([half, -half], 4)
    dx = px * math.cos(c)
    dy = py * math.cos(b) + px * math.sin(c) * math.sin(b)
    dz = py * math.sin(b) - px * math.sin(c) * math.cos(b)
    ca, sa = math.cos(a), math.sin(a)
    return x + ca * dx - sa * dy, y + sa * dx + ca * dy, dz


def lowest_tcp_over_floor(gripper: Gripper, clearance: float, grasp: tuple, bin: Bin | None) -> float:
    """The lowest TCP height [m] at which every fingertip corner of the tilted ``grasp`` (x, y, a,
    b, c, width) stays ``clearance`` [m] above the floor under it."""
    xs, ys, dz = fingertip_corners(gripper, *grasp)
    floor = bin.floor_height(xs, ys) if bin is not None else np.zeros_like(xs)
    return float(np.max(floor + clearance - dz))


def _less_tilt(lowest, pose: tuple, b_interval, c_interval) -> tuple[float, float, float]:
    """(b, c, z): both angles scaled down by the largest factor that keeps the fingertips over the
    floor at ``z`` [m], where that stays in the collision-free intervals; else the tilt as planned
    with the TCP raised to ``lowest(b, c)``."""
    b, c, z = pose
    low, high = 0.0, 1.0
    for _ in range(12):  # bisection on the scale: the corners' drop grows with the tilt
        middle = 0.5 * (low + high)
        low, high = (middle, high) if lowest(middle * b, middle * c) <= z else (low, middle)
    b_less, c_less = low * b, low * c
    section = math.atan(math.tan(c_less) / math.cos(b_less))
    if b_interval[0] <= b_less <= b_interval[1] and c_interval[0] <= section <= c_interval[1]:
        return b_less, c_less, z
    return b, c, lowest(b, c)


def fingertips_clear(
    gripper: Gripper, config: LateralConfig, spec, planar: tuple, bin: Bin | None, tilt: tuple, surface=None
):
    """(b, c, z, rejection or None) such that no tilted fingertip corner ends below the floor.

    ``planar``: (x, y, a, width); ``tilt``: (b, c, z, b interval, c interval) as planned.  The tilt
    is reduced first (both angles scaled by the largest factor that clears the floor and stays in
    the collision-free intervals); where the intervals need the tilt, or with
    ``fingertip_floor_keep_tilt``, the TCP is raised instead,
    and with the grasp point's ``surface`` height given [m] that is ``too_shallow`` when it leaves
    less depth than the depth check asks (with ``fingertip_floor_fallback`` the tilt is then
    reduced instead).  A fingertip outside the bin is ``outside_bin``.
    """
    (x, y, a, width), (b, c, z, b_interval, c_interval) = planar, tilt
    planned = z

    def lowest(b_: float, c_: float) -> float:
        return lowest_tcp_over_floor(gripper, config.floor_clearance, (x, y, a, b_, c_, width), bin)

    def too_shallow(z_: float) -> bool:
        return bool(
            surface is not None
            and config.min_grasp_depth > 0
            and z_ > planned
            and surface - z_ < min(config.min_grasp_depth, 0.5 * (surface - planned))
        )

    if lowest(b, c) > z + 1e-9:
        keep = config.fingertip_floor_keep_tilt and not (config.fingertip_floor_fallback and too_shallow(lowest(b, c)))
        b, c, z = (b, c, lowest(b, c)) if keep else _less_tilt(lowest, (b, c, z), b_interval, c_interval)
    if too_shallow(z):
        return b, c, z, Rejection.TOO_SHALLOW  # the jaws would close over the object's top
    if bin is not None:
        xs, ys, _ = fingertip_corners(gripper, x, y, a, b, c, width)
        if not bool(bin.contains_in_plane(spec.T_world_plane, xs, ys).all()):
            return b, c, z, Rejection.OUTSIDE_BIN
    return b, c, z, None
