"""A walled bin's floor normal from its walls' tops, where the floor itself is hardly seen.

The tops of four walls of one height are a plane parallel to the floor with the bin's whole width
as baseline; under clutter the floor's own points are few and its fitted normal can be degrees off.
Real totes' rims (lips, handles, flared walls) are less flat than a floor that shows, so
:func:`binpick.workspace.fit.fit_workspace` asks for this only where under 2 % of the points lie on
the floor (docs/experiments.md, "The floor's normal from the rim, only where the floor is hardly
seen").  Points (N, 3) float64 [m] in the camera frame; planes as :mod:`binpick.workspace.plane`.
"""

from __future__ import annotations

import numpy as np

from .plane import INLIER, plane_axes, refit

__all__ = ["rim_plane"]

_RIM_MIN = 0.03  # [m] walls at least this high give the floor's normal from their tops
_RIM_BAND = 0.015  # [m] points this close to the rim height are its tops
_RIM_MAX_TURN = 5.0  # [deg] a rim turned further from the floor is no plane parallel to it


def rim_plane(points: np.ndarray, normal: np.ndarray, offset: float, rectangle, rim: float):
    """(normal, offset) of the plane parallel to the walls' tops through the floor at the bin's
    centre, or None: walls under ``_RIM_MIN`` [m], a side without its top, or a rim more than
    ``_RIM_MAX_TURN`` from the floor.  The tops: points within ``_RIM_BAND`` of the rim height from
    1 cm inside to 6 cm outside the inner floor's rectangle ((centre u, v), (sides), angle [deg]
    in plane coordinates, metres)."""
    if rim < _RIM_MIN:
        return None
    (cu, cv), (side_a, side_b), angle = rectangle
    theta = np.deg2rad(angle)
    uv = points @ plane_axes(normal)[:, :2] - np.array([cu, cv])
    s, t = uv @ np.array([np.cos(theta), np.sin(theta)]), uv @ np.array([-np.sin(theta), np.cos(theta)])
    near_top = np.abs(points @ normal + offset - rim) < _RIM_BAND
    sides = [(np.abs(s) - side_a / 2, s), (np.abs(t) - side_b / 2, t)]
    in_band = [(beyond > -0.01) & (beyond < 0.06) & near_top for beyond, _ in sides]
    per_side = [int((band & (sign > 0)).sum()) for band, (_, sign) in zip(in_band, sides)]
    per_side += [int((band & (sign < 0)).sum()) for band, (_, sign) in zip(in_band, sides)]
    if min(per_side) < 50:
        return None
    tops = points[in_band[0] | in_band[1]]
    turned, _ = refit(tops, normal, float(-(tops @ normal).mean()), inlier=_RIM_BAND)
    turned, _ = refit(tops, turned, float(-(tops @ turned).mean()), inlier=INLIER)
    if np.degrees(np.arccos(min(1.0, abs(float(turned @ normal))))) > _RIM_MAX_TURN:
        return None
    turned = turned if turned @ normal > 0 else -turned
    centre = plane_axes(normal)[:, :2] @ np.array([cu, cv]) - offset * normal  # the floor at the bin's centre
    return turned, float(-turned @ centre)
