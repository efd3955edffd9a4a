"""The camera pose and the bin from one depth frame: what ``binpick setup`` writes for a new cell.

1. **Floor plane.** RANSAC over the back-projected points (camera frame), among planes that face
   the camera (normal within 60 deg of the view axis): of those with at least half the best
   support, the one farthest from the camera, so that the tops of boxes or the walls' rims never
   pass for the floor; then a least-squares refit to its inliers.
2. **Height map.** Every point's height above that plane, binned on a 5 mm grid in the plane.
3. **Bin.** A seed: the largest region of floor cells (within 1.5 cm of the plane) that does not
   reach the edge of the view (the largest of all where none is enclosed).  The region of cells
   lower than a threshold that holds the seed spills over the walls while the threshold is above
   their rim; the highest threshold at which it stays enclosed is the rim height, and the region
   then is the interior.  Where none is enclosed (walls that leave the view, or none), the rim is
   the 90th percentile of the raised cells just outside the seed, and the seed's rectangle is the
   bin; a rim under 2 cm means no walls: a table.  The interior's minimum-area rectangle gives the
   yaw, and the extent of its floor cells along it, half a cell further out on each side (the cell
   holding a wall's face reads as wall), the inner size and centre (the flat floor: tapered walls are
   not floor; objects that hide its edges keep the bin on the safe side).  The written wall height
   is the rim's statistic over each cell's median point, not its highest (which reads high by the
   noise).
4. **Frames.** The world frame is the bin's: origin at the centre of the inner floor, x along its
   longer side, z up.  The camera pose is T_world_cam in that frame.

Lengths in metres; points (N, 3) float in the camera's optical frame (x right, y down, z forward).
Wall thickness cannot be seen from above reliably; the bin gets the default thickness.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import cv2
import numpy as np

from ..errors import FrameError
from ..frame import RGBDFrame
from ..geometry import invert_transform, make_transform
from . import enclosure
from .basin import grown, largest_basin
from .bin import Bin
from .faces import to_wall_faces, without_edge_intruders
from .heightgrid import HeightGrid
from .plane import INLIER as _INLIER
from .plane import plane_axes as _plane_axes
from .plane import refit as _refit
from .plane import refit_inside
from .quality import FitQuality, doubts, measure_quality
from .rim import rim_plane

__all__ = ["WorkspaceFit", "fit_workspace", "fit_floor_plane"]

_FLOOR_BAND = 0.015  # [m] cells this close to the plane are floor
_NO_WALLS = 0.02  # [m] a rim lower than this is no wall
_FLAT = 0.008  # [m] the inner size is the extent of cells this close to the plane (not a wall's foot)
_CELL = 0.005  # [m] height map resolution
# [m] a walled floor's extent reaches this past its last cells: a cell keeps its highest point, so the
# one that holds a wall's face reads as wall, and the face lies anywhere in it (its centre on average).
_FACE_CELL = 0.5 * _CELL
_MAX_TILT = np.deg2rad(60.0)  # the floor's normal lies within this of the view axis
_WALLED = 0.3  # a floor region is enclosed by walls when this share of the cells round it is raised
_INNER_MARGIN = 0.02  # [m] the inner floor's refit keeps this far inside the walls' feet
_RIM_FROM, _RIM_UNTIL = 0.002, 0.02  # the walls' tops give the normal where this share of the points is floor


@dataclass(frozen=True)
class WorkspaceFit:
    """What :func:`fit_workspace` found."""

    T_world_cam: np.ndarray
    """(4, 4) camera pose in the bin's frame (the new world frame)."""
    bin: Bin
    """The bin (identity pose: it defines the world) or, without walls, the table workspace."""
    floor_rms: float
    """RMS distance [m] of the floor inliers from the fitted plane."""
    floor_fraction: float
    """Share of the measured points that lie on the floor plane."""
    walls: bool
    """Whether walls were found (False: a table)."""
    quality: FitQuality
    """How much to trust it (:mod:`binpick.workspace.quality`)."""


def fit_floor_plane(points: np.ndarray, rng: np.random.Generator, iterations: int = 400) -> tuple[np.ndarray, float]:
    """(unit normal n (3,) towards the camera, offset d) of the floor plane n . p + d = 0 in the
    points' (camera) frame; see the module docstring."""
    sample = points[rng.choice(len(points), min(len(points), 20000), replace=False)]
    candidates = []
    for _ in range(iterations):
        a, b, c = sample[rng.choice(len(sample), 3, replace=False)]
        normal = np.cross(b - a, c - a)
        if np.linalg.norm(normal) < 1e-9:
            continue
        normal /= np.linalg.norm(normal)
        if normal[2] > 0:  # orient towards the camera (which looks along +z)
            normal = -normal
        if np.arccos(min(1.0, -normal[2])) > _MAX_TILT:
            continue
        offset = -float(normal @ a)
        support = int((np.abs(sample @ normal + offset) < _INLIER).sum())
        candidates.append((support, offset, normal))
    if not candidates:
        raise FrameError("no plane facing the camera was found in the depth image: is the floor in view?")
    best = max(support for support, _, _ in candidates)
    # Of the well-supported planes, the farthest: n points to the camera, so the distance is +offset.
    _, offset, normal = max((c for c in candidates if c[0] >= 0.5 * best), key=lambda c: c[1])
    return _refit(points, normal, offset)


def fit_workspace(
    frame: RGBDFrame,
    rng: np.random.Generator | None = None,
    region: np.ndarray | None = None,
    table: bool = False,
    inner_size: tuple[float, float] | None = None,
) -> WorkspaceFit:
    """The bin (or table) and the camera pose in its frame, from one frame (see the module docstring).

    ``region`` (H, W) bool: only these pixels are looked at (a region of interest, a mask); ``table``:
    no walls are looked for; ``inner_size`` (W, H) [m]: the bin's known inner size (the fit finds its
    centre, yaw and wall height).  A table fit that holds a basin (:mod:`binpick.workspace.basin`,
    a bin standing on the fitted plane; or, with none, walls all round where the camera looks) is
    fitted again on the basin and its walls; that fit is taken when it finds walls and no doubt,
    else the table fit is returned with the basin's area in its quality (a doubt)."""
    rng = rng or np.random.default_rng(0)
    fit, basin_pixels = _fit_region(frame, rng, region, table, inner_size)
    if basin_pixels is None:
        return fit
    inside = _fit_region(frame, rng, basin_pixels, False, inner_size)[0]
    if inside.walls and not doubts(inside.quality, True, size_known=inner_size is not None):
        return inside
    return fit


def _fit_region(frame: RGBDFrame, rng, region, table: bool, inner_size):
    """(the fit on ``region``'s pixels, the (H, W) pixels of a basin in a table fit or None)."""
    depth = frame.depth if region is None else np.where(region, frame.depth, np.nan).astype(np.float32)
    points, pixel_index = frame.camera.depth_to_points(depth, frame="cam")
    points = points.astype(np.float64)
    if len(points) < 1000:
        raise FrameError(f"only {len(points)} pixels have depth: too few to find the floor")
    normal, offset = _floor_plane(points, rng)
    on_plane = _fitted_on(points, normal, offset, table)
    grid, _, floor, (rectangle, walls, rim) = on_plane
    if walls and _RIM_FROM <= _floor_inliers(points, grid, floor, normal, offset).mean() < _RIM_UNTIL:
        tilted = rim_plane(points, normal, offset, rectangle, rim)
        if tilted is not None:  # a floor hidden under objects: the walls' tops give its normal
            normal, offset = tilted
            on_plane = _fitted_on(points, normal, offset, table)
    fitted = _fit_on_plane(frame, points, pixel_index, (normal, offset), on_plane, table, inner_size)
    if fitted[0].walls and not doubts(fitted[0].quality, True, size_known=inner_size is not None):
        # Objects cut the floor into pieces and the plane came from one: refit it to all of them.
        refitted = refit_inside(points, normal, offset, on_plane[3][0], _INNER_MARGIN, _FLOOR_BAND)
        if refitted is not None:
            on_refitted = _fitted_on(points, *refitted, table)
            again = _fit_on_plane(frame, points, pixel_index, refitted, on_refitted, table, inner_size)
            if again[0].walls and _same_bin(fitted[0], again[0]):
                return again
    return fitted


def _same_bin(first: WorkspaceFit, refined: WorkspaceFit) -> bool:
    """Whether ``refined`` is ``first``'s bin with its plane refined: the inner floor's centre moved
    and each inner side changed by at most one grid cell (a refit that finds another bin is not)."""
    T_first_refined = first.T_world_cam @ invert_transform(refined.T_world_cam)  # bin frames: world
    moved = float(np.linalg.norm(T_first_refined[:2, 3]))
    sides = np.abs(np.sort(first.bin.inner_size) - np.sort(refined.bin.inner_size))
    return moved <= _CELL and bool(np.all(sides <= _CELL))


def _fit_on_plane(frame: RGBDFrame, points: np.ndarray, pixel_index, plane, on_plane, table: bool, inner_size):
    """(the fit, a table fit's basin pixels or None) on the floor ``plane`` (normal, offset), with
    ``on_plane`` what :func:`_fitted_on` found there; ``table`` and ``inner_size`` as
    :func:`fit_workspace`'s."""
    (normal, offset), (grid, look, floor, (rectangle, walls, rim)) = plane, on_plane
    if walls:  # the floor's edge in a wall's shadow falls short of the wall: the tops say where it stands
        rectangle = to_wall_faces(grid.height, grid.origin, _CELL, rectangle, rim)
    elif inner_size is None:  # a table: what enters the view from its edge is no part of the workspace
        rectangle = without_edge_intruders(grid.height, grid.origin, _CELL, rectangle)
    inliers = _floor_inliers(points, grid, floor, normal, offset)
    heights = points[inliers] @ normal + offset
    rms, share = float(np.sqrt(np.mean(heights**2))), float(inliers.mean())
    figures = (grid.height, grid.origin, _CELL)
    quality = measure_quality(*figures, rectangle, rim if walls else 0.0, normal, look, share, rms)
    if inner_size is not None:
        rectangle = _sized(rectangle, inner_size, quality.rim_coverage)
        quality = measure_quality(*figures, rectangle, rim if walls else 0.0, normal, look, share, rms)
    basin_pixels = None
    if not walls and not table:
        basin, area = largest_basin(grid.height, _CELL)
        if basin is None:
            basin, area = enclosure.walled_at_look(grid, look, _NO_WALLS)
        if basin is not None:
            quality = replace(quality, basin_m2=area)
            basin_pixels = np.zeros(frame.depth.size, bool)  # the pixels whose points fall in it, walls and all
            basin_pixels[pixel_index[grown(basin, _CELL).ravel()[grid.cell_of_point]]] = True
            basin_pixels = basin_pixels.reshape(frame.depth.shape)
    T_world_cam, bin = _placed(rectangle, normal, offset, _wall_height(grid, rectangle, rim) if walls else 0.0)
    return WorkspaceFit(T_world_cam, bin, rms, share, walls, quality), basin_pixels


def _floor_plane(points: np.ndarray, rng) -> tuple[np.ndarray, float]:
    """The floor plane: RANSAC's (:func:`fit_floor_plane`), then refitted to the bin's floor."""
    normal, offset = fit_floor_plane(points, rng)
    # The farthest big plane may be the table the bin stands on: refit to the floor enclosed by walls.
    grid, cell_of_point = _grid_for(points, normal, offset)
    on_floor = _bin_floor(grid, _look(normal, offset))
    on_floor = on_floor.ravel()[cell_of_point] & (np.abs(points @ normal + offset) < _FLOOR_BAND)
    normal, offset = _refit(points[on_floor], normal, offset, inlier=_FLOOR_BAND)
    return _refit(points[on_floor], normal, offset)  # then the floor itself, not what lies flat on it


def _fitted_on(points: np.ndarray, normal: np.ndarray, offset: float, table: bool):
    """(height grid, where the camera looks, the floor's cells, (rectangle, walls, rim)) on a plane."""
    grid, _ = _grid_for(points, normal, offset)
    look = _look(normal, offset)
    floor = _bin_floor(grid, look)
    return grid, look, floor, _bin_rectangle(grid, floor, table)


def _floor_inliers(points: np.ndarray, grid, floor: np.ndarray, normal: np.ndarray, offset: float) -> np.ndarray:
    """(N,) bool: the points on the floor, in its cells and within ``_INLIER`` of the plane."""
    return floor.ravel()[grid.cell_of_point] & (np.abs(points @ normal + offset) < _INLIER)


def _placed(rectangle, normal: np.ndarray, offset: float, rim: float) -> tuple[np.ndarray, Bin]:
    """(T_world_cam (4, 4) with the world at the inner floor's centre, x along its longer side; the bin)."""
    (cu, cv), (side_a, side_b), angle = rectangle
    yaw = np.deg2rad(angle) + (0.0 if side_a >= side_b else np.pi / 2)  # x along the longer side
    axes = _plane_axes(normal)
    centre_cam = axes[:, :2] @ np.array([cu, cv]) - offset * normal
    x_bin = axes[:, :2] @ np.array([np.cos(yaw), np.sin(yaw)])
    T_cam_bin = make_transform(np.column_stack([x_bin, np.cross(normal, x_bin), normal]), centre_cam)
    return invert_transform(T_cam_bin), Bin((max(side_a, side_b), min(side_a, side_b)), rim)


def _sized(rectangle, inner_size: tuple[float, float], coverage: tuple[float, ...]):
    """``rectangle`` with the known ``inner_size`` (W, H) [m], its longer side along the fitted longer
    side.  Where the fit is shorter (a wall out of view), it grows away from the side whose wall
    was seen better (``coverage``: +along, -along, +across, -across, as
    :attr:`~binpick.workspace.quality.FitQuality.rim_coverage`)."""
    (cu, cv), (side_a, side_b), angle = rectangle
    longer, shorter = max(inner_size), min(inner_size)
    known_a, known_b = (longer, shorter) if side_a >= side_b else (shorter, longer)
    theta = np.deg2rad(angle)
    along, across = np.array([np.cos(theta), np.sin(theta)]), np.array([-np.sin(theta), np.cos(theta)])
    shift = np.zeros(2)
    for axis, fitted, known, (plus, minus) in (
        (along, side_a, known_a, coverage[:2]),
        (across, side_b, known_b, coverage[2:]),
    ):
        if known > fitted and plus != minus:
            shift += 0.5 * (known - fitted) * (1.0 if plus < minus else -1.0) * axis
    return (float(cu + shift[0]), float(cv + shift[1])), (known_a, known_b), angle


def _look(normal: np.ndarray, offset: float) -> np.ndarray:
    """(u, v) [m] in the plane where the camera's optical axis meets it (the camera looks at the bin)."""
    along = -offset / min(float(normal[2]), -1e-6)  # normal points at the camera: n_z < 0
    return _plane_axes(normal)[:, :2].T @ np.array([0.0, 0.0, along])


def _grid_for(points: np.ndarray, normal: np.ndarray, offset: float):
    """(the height grid of the points above the plane, each point's flat cell index)."""
    grid = HeightGrid(points @ _plane_axes(normal)[:, :2], points @ normal + offset, _CELL)
    return grid, grid.cell_of_point


def _bin_floor(grid: HeightGrid, look: np.ndarray) -> np.ndarray:
    """(rows, cols) bool: the floor region of the bin.  Of the regions of cells within
    ``_FLOOR_BAND`` of the plane that walls enclose (they do not reach the edge of the view) and are
    at least half the largest one's size, the nearest to ``look`` (u, v) [m], where the camera's
    axis meets the plane (pieces of one floor between objects lead to the same bin; of two bins,
    the one the camera looks at); the largest region of all where none is enclosed (a table, or a
    bin wider than the view)."""
    band = np.isfinite(grid.height) & (np.abs(np.nan_to_num(grid.height, nan=1.0)) < _FLOOR_BAND)
    count, labels, stats, _ = cv2.connectedComponentsWithStats(band.astype(np.uint8), connectivity=4)
    if count <= 1:
        raise FrameError("the floor plane was found but hardly any of it is visible: is the bin in view?")
    rows, cols = band.shape
    left, top = stats[1:, cv2.CC_STAT_LEFT], stats[1:, cv2.CC_STAT_TOP]
    right, bottom = left + stats[1:, cv2.CC_STAT_WIDTH], top + stats[1:, cv2.CC_STAT_HEIGHT]
    area = stats[1:, cv2.CC_STAT_AREA].astype(float)
    enclosed = (left > 0) & (top > 0) & (right < cols) & (bottom < rows) & (area >= 50)
    raised = np.nan_to_num(grid.height, nan=-1.0) >= _FLOOR_BAND
    for index in np.flatnonzero(enclosed):  # by walls (raised cells), not by holes in the depth
        enclosed[index] = _raised_border(labels, index + 1, stats[index + 1], raised) >= _WALLED
    if not enclosed.any():
        label = 1 + int(np.argmax(area))
        if area[label - 1] < 50:
            raise FrameError("the floor plane was found but hardly any of it is visible: is the bin in view?")
        return labels == label
    big = np.flatnonzero(enclosed & (area >= 0.5 * area[enclosed].max())) + 1
    look_cell = (np.asarray(look) - grid.origin) / _CELL
    distance = [np.min(np.linalg.norm(np.argwhere(labels == b) + 0.5 - look_cell, axis=1)) for b in big]
    return labels == big[int(np.argmin(distance))]


def _raised_border(labels: np.ndarray, label: int, box, raised: np.ndarray) -> float:
    """The share of the cells just outside region ``label`` (its bounding ``box`` from
    connectedComponentsWithStats) that stand above the floor band (walls, objects)."""
    x, y, w, h = (int(v) for v in box[:4])
    r0, r1, c0, c1 = max(y - 1, 0), y + h + 1, max(x - 1, 0), x + w + 1
    region = labels[r0:r1, c0:c1] == label
    border = (cv2.dilate(region.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0) & ~region
    return float(raised[r0:r1, c0:c1][border].mean()) if border.any() else 0.0


def _bin_rectangle(grid: HeightGrid, seed: np.ndarray, table: bool = False):
    """((centre u, v), (side, side), angle [deg]) of the inner floor in plane coordinates, whether
    walls were found and the rim height [m]; ``seed`` is a piece of the bin's floor; ``table``: the
    user says there are no walls."""
    flat = np.abs(np.nan_to_num(grid.height, nan=1.0)) < _FLAT
    if table:
        _, _, angle = _min_area_rectangle(seed, grid)
        return _extent_along(seed & flat, grid, angle), False, 0.0
    interior, rim = enclosure.interior(grid, seed, _NO_WALLS)
    if interior is None:  # no walls all round: a table, or a bin whose walls leave the view
        rim = _rim_height(grid, seed)
        _, _, angle = _min_area_rectangle(seed, grid)
        walls = rim >= _NO_WALLS
        return _extent_along(seed & flat, grid, angle, _FACE_CELL if walls else 0.0), walls, rim if walls else 0.0
    _, _, angle = _min_area_rectangle(interior, grid)  # the walls give the orientation ...
    # The walls' tops seen just outside: the enclosing threshold is lower where the tops have gaps.
    rim = max(rim, _rim_height(grid, interior))
    # ... and the size: what lies inside them below half their height (objects along a wall hide
    # the flat floor's edge, not the wall's foot; a flared wall counts up to half its height).
    low = interior & (np.nan_to_num(grid.height, nan=np.inf) < 0.5 * rim)
    return _extent_along(low if low.any() else interior & flat, grid, angle, _FACE_CELL), True, rim


def _wall_height(grid: HeightGrid, rectangle, rim: float) -> float:
    """The bin's wall height [m] to write: :func:`_rim_height` round the inner ``rectangle`` over
    each cell's median point (the rim that decided the fit is from the highest ones, which read high
    by the noise); ``rim`` itself where that finds walls beside fewer than two sides."""
    return min(_rim_height(grid, grid.inside(rectangle), grid.median_height()) or rim, rim)


def _rim_height(grid: HeightGrid, floor: np.ndarray, height: np.ndarray | None = None) -> float:
    """For walls not seen all round: the rim height [m], 0 when few cells around the floor are raised
    or they are raised beside fewer than two of its sides.

    Per side of the floor's rectangle, the 90th percentile of the raised cells (over ``_NO_WALLS``)
    in a 3 cm band just outside the floor region; then the median over the sides where a wall was
    seen.  The median because a bin's walls are one height while one side's band can reach what
    stands beyond the bin (taller than its wall) where the walls leave the view.  ``height``: the
    cells' heights to take (rows, cols) [m], the grid's highest points by default.
    """
    reach = int(round(0.03 / _CELL))
    floor = enclosure.filled(floor)  # objects standing on the floor are holes in it, not its edge
    grown = cv2.dilate(floor.astype(np.uint8), np.ones((2 * reach + 1, 2 * reach + 1), np.uint8)) > 0
    hull = cv2.dilate(floor.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0
    height = grid.height if height is None else height
    band = grown & ~hull & np.isfinite(height)
    heights = height[band]
    if (heights > _NO_WALLS).sum() < 0.05 * max(heights.size, 1):
        return 0.0
    side = _side_of(np.argwhere(band), floor)
    rims = []
    for label in range(4):
        raised = heights[(side == label) & (heights > _NO_WALLS)]
        if raised.size >= max(3, 0.05 * np.count_nonzero(side == label)):
            rims.append(np.percentile(raised, 90))
    # Something raised beside one side only (a robot's fingers in view, a box beside a table) is no bin.
    return float(np.median(rims)) if len(rims) >= 2 else 0.0


def _side_of(cells: np.ndarray, floor: np.ndarray) -> np.ndarray:
    """(N,) int in 0..3: which side of ``floor``'s minimum-area rectangle each (row, col) cell lies beyond."""
    (centre_col, centre_row), (width, height), angle = cv2.minAreaRect(np.argwhere(floor)[:, ::-1].astype(np.float32))
    theta = np.deg2rad(angle)
    offset = cells[:, ::-1] - (centre_col, centre_row)
    along = (offset @ (np.cos(theta), np.sin(theta))) / max(0.5 * width, 1.0)
    across = (offset @ (-np.sin(theta), np.cos(theta))) / max(0.5 * height, 1.0)
    return np.where(np.abs(along) >= np.abs(across), np.where(along > 0, 0, 1), np.where(across > 0, 2, 3))


def _extent_along(mask: np.ndarray, grid: HeightGrid, angle: float, beyond: float = 0.0):
    """The rectangle, with sides at ``angle`` [deg] to the u axis, that holds the cells of ``mask``
    and ``beyond`` [m] more on each side: ((centre u, v), (side along angle, side across), angle),
    as :func:`_min_area_rectangle`."""
    theta = np.deg2rad(angle)
    axes = np.array([[np.cos(theta), np.sin(theta)], [-np.sin(theta), np.cos(theta)]])
    if not mask.any():
        raise FrameError(
            "no flat floor was found in the depth image (within 8 mm of the fitted plane): is the floor in view?"
        )
    centres = grid.origin + (np.argwhere(mask) + 0.5) * _CELL
    local = centres @ axes.T
    # The 0.25th-99.75th percentiles, not the extremes: stray floor-height cells on sloped walls or in
    # sensor noise must not widen the bin.
    margin = 0.5 * _CELL + beyond
    low, high = np.percentile(local, 0.25, axis=0) - margin, np.percentile(local, 99.75, axis=0) + margin
    centre = axes.T @ (0.5 * (low + high))
    return (float(centre[0]), float(centre[1])), (float(high[0] - low[0]), float(high[1] - low[1])), float(angle)


def _min_area_rectangle(mask: np.ndarray, grid: HeightGrid):
    cells = np.argwhere(mask).astype(np.float64)
    corners = np.concatenate([cells + offset for offset in ((0, 0), (0, 1), (1, 0), (1, 1))])  # cell corners
    centre, (side_a, side_b), angle = cv2.minAreaRect((grid.origin + corners * _CELL).astype(np.float32))
    return (float(centre[0]), float(centre[1])), (float(side_a), float(side_b)), float(angle)
