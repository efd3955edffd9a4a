"""How much to trust a fitted bin: the figures ``binpick setup`` writes, and the rules that refuse a fit.

A fit (:func:`binpick.workspace.fit.fit_workspace`) can be wrong in ways that look plausible: a
wall or a box top taken for the floor, a chain of objects taken for a rim, the ground beside a
bin taken for a table.  Each leaves a trace in the heights above the fitted plane, measured here
on the fit's height grid (cells of ``cell`` metres in the plane; heights [m] above the floor, NaN
unknown):

``tilt_deg``               the floor's normal against the camera's axis (a wall taken for the floor
                           is steep);
``floor_fraction``         share of the measured points on the floor plane;
``plane_residual``         RMS distance [m] of the floor points from the plane;
``below_floor``            share of the known cells inside the inner rectangle lying more than 2 cm
                           below the floor: inside a bin nothing is (a wall or a box top taken for
                           the floor has the real floor behind it);
``rim_coverage``           per side of the inner rectangle (+u, -u, +v, -v in the rectangle's
                           axes), the share of positions along it where something in a 6 cm band
                           outside stands at least half the rim high (a side that is no wall: low),
                           with ``rim_positions``, how many positions each share is of: walls are
                           refused on the share's 95 % lower bound (a few positions prove little);
``floor_beyond``           per side, the share of known cells 6-12 cm beyond it at the floor's own
                           height (within 5 mm): more floor beyond a fitted wall (objects taken for
                           it), or a tray on a table; a figure to look at, not a refusal (a bin on a
                           table of its floor's height is as common);
``out_of_view``            the share of the inner rectangle beyond the edge of what the camera saw
                           (its size there is a guess);
``look_offset``            how far [m] outside the inner rectangle the camera's axis meets the floor
                           (0: inside; the camera looks at the bin or table it serves).

:func:`doubts` turns them into refusals, each one line naming the figure and the option that
fixes it; :func:`cautions` into warnings, for what a right fit can show too (a fit is written
with them, and ``setup.json`` and the command's output say them).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import SetupRefused
from ..stats import wilson_lower
from .faces import beyond_view

__all__ = ["FitQuality", "SetupLimits", "measure_quality", "doubts", "cautions", "check_fit"]

_BELOW = 0.02  # [m] cells this far below the floor are behind it
_LEVEL = 0.005  # [m] cells this close to the plane are at the floor's own height
_BAND = 0.06  # [m] the band outside each side where the wall is looked for (flared walls reach out)


@dataclass(frozen=True)
class SetupLimits:
    """When a fit is refused (see :func:`doubts`); ``binpick setup`` options change them."""

    max_tilt_deg: float = 50.0
    """The floor's normal may lie this far from the camera's axis [deg] (``--max-tilt``)."""
    max_below_floor: float = 0.02
    """Share of the inner floor's cells that may lie behind the floor."""
    min_rim_coverage: float = 0.5
    """Share of each side's band that must stand as a wall, for a bin with walls: at the share's
    one-sided 95 % lower bound over the positions seen (:meth:`FitQuality.walled_bound`)."""
    max_floor_beyond: float = 0.3
    """Share of a band beyond a fitted wall at the floor's height above which setup warns."""
    max_out_of_view: float = 0.02
    """Share of the fitted inner floor that may lie beyond what the camera saw."""
    max_look_offset: float = 0.05
    """How far [m] outside the fitted floor the camera's axis may meet it."""
    min_floor_fraction: float = 0.002
    """Share of the measured points that must lie on a walled bin's floor plane: with fewer (a bin
    full to the brim) the plane and the floor's extent are guesses."""


@dataclass(frozen=True)
class FitQuality:
    """The figures of one fit (see the module docstring)."""

    tilt_deg: float
    floor_fraction: float
    plane_residual: float
    below_floor: float
    rim_coverage: tuple[float, float, float, float]
    floor_beyond: tuple[float, float, float, float]
    out_of_view: float
    look_offset: float
    basin_m2: float = 0.0
    rim_positions: tuple[int, int, int, int] | None = None
    """The positions each side's ``rim_coverage`` is a share of (None: not counted; the share alone decides)."""

    def walled_bound(self) -> tuple[float, ...]:
        """Per side, the lower confidence bound of its coverage (the coverage where not counted)."""
        if self.rim_positions is None:
            return tuple(self.rim_coverage)
        return tuple(wilson_lower(share, n) for share, n in zip(self.rim_coverage, self.rim_positions))

    def to_dict(self) -> dict:
        return {
            "tilt_deg": round(self.tilt_deg, 2),
            "floor_fraction": round(self.floor_fraction, 4),
            "plane_residual": round(self.plane_residual, 5),
            "below_floor": round(self.below_floor, 4),
            "rim_coverage": [round(side, 3) for side in self.rim_coverage],
            "floor_beyond": [round(side, 3) for side in self.floor_beyond],
            "out_of_view": round(self.out_of_view, 4),
            "look_offset": round(self.look_offset, 4),
            "basin_m2": round(self.basin_m2, 4),
            "rim_positions": None if self.rim_positions is None else list(self.rim_positions),
        }


def measure_quality(
    heights: np.ndarray,
    origin: np.ndarray,
    cell: float,
    rectangle,
    rim: float,
    normal: np.ndarray,
    look: np.ndarray,
    floor_fraction: float,
    plane_residual: float,
) -> FitQuality:
    """The figures of a fit: ``heights`` (rows, cols) [m] above the plane on the grid whose cell
    (0, 0) has its corner at ``origin`` (u, v) [m]; ``rectangle`` ((centre u, v), (side, side),
    angle [deg]) the inner floor; ``rim`` [m] (0: a table); ``normal`` (3,) the floor's unit
    normal in the camera frame, pointing at the camera; ``look`` (u, v) [m] where the camera's axis
    meets the plane."""
    (cu, cv), (side_a, side_b), angle = rectangle
    theta = math.radians(angle)
    rows, cols = np.indices(heights.shape)
    u, v = origin[0] + (rows + 0.5) * cell, origin[1] + (cols + 0.5) * cell
    along = (u - cu) * math.cos(theta) + (v - cv) * math.sin(theta)
    across = -(u - cu) * math.sin(theta) + (v - cv) * math.cos(theta)
    known = np.isfinite(heights)
    inside = (np.abs(along) <= 0.5 * side_a) & (np.abs(across) <= 0.5 * side_b)
    inner_known = inside & known
    below = float((heights[inner_known] < -_BELOW).mean()) if inner_known.any() else 1.0
    coverage, positions = _rim_coverage(heights, known, along, across, (side_a, side_b), rim)
    beyond = _floor_beyond(heights, known, along, across, (side_a, side_b)) if rim > 0 else (0.0,) * 4
    unseen = float((inside & beyond_view(known)).sum() / max(int(inside.sum()), 1))
    tilt = math.degrees(math.acos(min(1.0, abs(float(normal[2])))))
    offset = np.array([look[0] - cu, look[1] - cv])
    local = np.abs([offset @ (math.cos(theta), math.sin(theta)), offset @ (-math.sin(theta), math.cos(theta))])
    look_offset = float(np.linalg.norm(np.maximum(local - 0.5 * np.array([side_a, side_b]), 0.0)))
    figures = (tilt, floor_fraction, plane_residual, below, coverage, beyond, unseen, look_offset)
    return FitQuality(*figures, rim_positions=positions)


def _rim_coverage(heights, known, along, across, sides, rim: float) -> tuple[tuple[float, ...], tuple[int, ...]]:
    """Per side (+along, -along, +across, -across), the share of the positions along it (1 cm
    apart) where something in the band just outside stands at least half the rim high (all 0 for
    a table).  The highest cell per position, so that a flared wall, which reaches its rim a few
    centimetres out, counts as a vertical one does; positions with no known cell are left out.
    Returns the shares and the numbers of positions they are shares of."""
    if rim <= 0:
        return (0.0, 0.0, 0.0, 0.0), (0, 0, 0, 0)
    half_a, half_b = 0.5 * sides[0], 0.5 * sides[1]
    sides_bands = (
        ((along > half_a) & (along <= half_a + _BAND) & (np.abs(across) <= half_b), across),
        ((along < -half_a) & (along >= -half_a - _BAND) & (np.abs(across) <= half_b), across),
        ((across > half_b) & (across <= half_b + _BAND) & (np.abs(along) <= half_a), along),
        ((across < -half_b) & (across >= -half_b - _BAND) & (np.abs(along) <= half_a), along),
    )
    shares, counts = zip(*(_covered(heights, known & band, position, 0.5 * rim) for band, position in sides_bands))
    return tuple(shares), tuple(counts)


def _floor_beyond(heights, known, along, across, sides) -> tuple[float, float, float, float]:
    """Per side (as :func:`_rim_coverage`), the share of known cells 6-12 cm beyond it within 5 mm of the floor."""
    half_a, half_b = 0.5 * sides[0], 0.5 * sides[1]
    near, far = _BAND, 2 * _BAND
    bands = (
        (along > half_a + near) & (along <= half_a + far) & (np.abs(across) <= half_b),
        (along < -half_a - near) & (along >= -half_a - far) & (np.abs(across) <= half_b),
        (across > half_b + near) & (across <= half_b + far) & (np.abs(along) <= half_a),
        (across < -half_b - near) & (across >= -half_b - far) & (np.abs(along) <= half_a),
    )
    level = known & (np.abs(np.nan_to_num(heights, nan=1.0)) < _LEVEL)
    return tuple(float(level[band].sum() / max(int((band & known).sum()), 1)) for band in bands)


def _covered(heights: np.ndarray, band: np.ndarray, position: np.ndarray, wall: float) -> tuple[float, int]:
    """(share of the 1 cm positions of the known ``band`` cells whose highest cell reaches ``wall``
    [m], the number of those positions)."""
    if not band.any():
        return 0.0, 0
    slot = np.floor(position[band] / 0.01).astype(np.int64)
    slot -= slot.min()
    top = np.full(slot.max() + 1, -np.inf)
    np.maximum.at(top, slot, heights[band])
    seen = np.isfinite(top)
    return float((top[seen] >= wall).mean()), int(seen.sum())


def doubts(
    quality: FitQuality, walls: bool, limits: SetupLimits = SetupLimits(), size_known: bool = False
) -> list[str]:
    """Why the fit should not be written, one line each naming the figure and the option to pass
    (empty: no doubt).  ``size_known``: the user gave the inner size, so walls out of view and a
    floor that reaches the view's edge are no doubt."""
    found = []
    if quality.tilt_deg > limits.max_tilt_deg:
        found.append(
            f"the fitted floor is tilted {quality.tilt_deg:.1f} deg from the camera's axis (limit "
            f"{limits.max_tilt_deg:.0f}): a wall may have been taken for it; pass --mask or --roi to show the "
            "floor, or --max-tilt if the camera is that oblique"
        )
    if walls and quality.floor_fraction < limits.min_floor_fraction:
        found.append(
            f"only {100 * quality.floor_fraction:.2f} % of the points lie on the fitted floor (at least "
            f"{100 * limits.min_floor_fraction:.1f} %): its plane and extent are guesses; take the frame of an emptier "
            "bin, or pass --mask or --roi around the floor that shows"
        )
    if quality.below_floor > limits.max_below_floor:
        found.append(
            f"{100 * quality.below_floor:.0f} % of the fitted inner floor lies more than 2 cm below the fitted "
            "plane: a wall or an object's top was taken for the floor; pass --mask or --roi to show the floor"
        )
    bound = quality.walled_bound()
    if walls and not size_known and min(bound) < limits.min_rim_coverage:
        seen = sum(side >= limits.min_rim_coverage for side in bound)
        of = "" if quality.rim_positions is None else f" of {', '.join(map(str, quality.rim_positions))} positions"
        found.append(
            f"walls stand on only {seen} of the 4 sides of the fitted floor (coverage "
            f"{', '.join(f'{side:.2f}' for side in quality.rim_coverage)}{of}): objects may have been taken for a "
            "rim, or the bin reaches out of view; pass --inner-size W,H (a known bin), --table (no walls) or --roi"
        )
    if quality.look_offset > limits.max_look_offset:
        found.append(
            f"the camera looks {100 * quality.look_offset:.0f} cm beside the fitted {'bin' if walls else 'table'}: "
            "something else was fitted; pass --roi X0,Y0,X1,Y1 or --mask PNG around the bin"
        )
    if not walls and quality.basin_m2 > 0:
        found.append(
            f"an area of {quality.basin_m2:.2f} m2 walled all round lies on the fitted table: a bin standing on it? "
            "pass --roi X0,Y0,X1,Y1 or --mask PNG around the bin, or --table if it is none"
        )
    if walls and not size_known and quality.out_of_view > limits.max_out_of_view:
        found.append(
            f"{100 * quality.out_of_view:.0f} % of the fitted bin lies beyond the edge of the view: its size is a "
            "guess; pass --inner-size W,H"
        )
    return found


def check_fit(fit, limits: SetupLimits = SetupLimits(), size_known: bool = False) -> None:
    """Raise :class:`~binpick.errors.SetupRefused` with the first of :func:`doubts` (and how many
    more there are) when ``fit`` (a :class:`~binpick.workspace.fit.WorkspaceFit`) is doubtful."""
    found = doubts(fit.quality, fit.walls, limits, size_known)
    if found:
        more = f" ({len(found) - 1} more in setup.json)" if len(found) > 1 else ""
        raise SetupRefused(f"setup refused: {found[0]}{more}")


def cautions(
    quality: FitQuality, walls: bool, limits: SetupLimits = SetupLimits(), size_known: bool = False
) -> list[str]:
    """What a right fit can show too, but a wrong one often does: warnings, one line each."""
    found = []
    if walls and not size_known and max(quality.floor_beyond) > limits.max_floor_beyond:
        share = max(quality.floor_beyond)
        found.append(
            f"the floor goes on beyond a fitted wall ({100 * share:.0f} % of a band 6-12 cm beyond it lies at floor "
            "height): objects along a wall may have been taken for it, or the bin stands on ground of its floor's "
            "height; look at setup.png, and pass --inner-size W,H or --roi if the bin is larger"
        )
    return found
