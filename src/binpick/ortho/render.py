"""Rendering orthographic images: a z-buffer over a point cloud or a depth image (kernels of
:mod:`binpick.jit`: compiled loops, or their vectorised NumPy versions with the same arithmetic).

Each cell keeps the point nearest the orthographic viewer, i.e. the highest one above the plane
(the first in pixel order among equal heights); :func:`zbuffer_reference` is the plain NumPy oracle
the kernels are tested against.
"""

from __future__ import annotations

import numpy as np

from ..camera import Camera
from ..errors import FrameError
from ..geometry import invert_transform
from ..jit import kernel
from .image import OrthoImage, OrthoSpec

__all__ = ["render_points", "render_depth", "zbuffer_reference"]


def _projection(T_plane_src: np.ndarray, spec: "OrthoSpec") -> np.ndarray:
    """(3, 4) float64 map from source-frame points to (continuous col, continuous row, height)."""
    rows, cols = spec.shape
    p = spec.pixels_per_metre
    projection = np.empty((3, 4))
    projection[0] = p * T_plane_src[0]
    projection[0, 3] += cols / 2.0
    projection[1] = -p * T_plane_src[1]
    projection[1, 3] += rows / 2.0
    projection[2] = T_plane_src[2]
    return projection


def _zbuffer_points_py(points, projection, rows, cols, low, high, best, winner):
    m = projection
    for i in range(points.shape[0]):
        x = points[i, 0]
        y = points[i, 1]
        z = points[i, 2]
        height = m[2, 0] * x + m[2, 1] * y + m[2, 2] * z + m[2, 3]
        col = m[0, 0] * x + m[0, 1] * y + m[0, 2] * z + m[0, 3]
        row = m[1, 0] * x + m[1, 1] * y + m[1, 2] * z + m[1, 3]
        # Written as positive tests so that NaN fails them; int() truncation equals floor for >= 0.
        if height >= low and height <= high and col >= 0.0 and col < cols and row >= 0.0 and row < rows:
            cell = int(row) * cols + int(col)
            if height > best[cell]:
                best[cell] = height
                winner[cell] = i


def _zbuffer_depth_py(depth, fx, fy, cx, cy, projection, rows, cols, low, high, best, winner):
    m = projection
    image_rows, image_cols = depth.shape
    flat = depth.ravel()
    inverse_fx = 1.0 / fx
    inverse_fy = 1.0 / fy
    for v in range(image_rows):
        ray_y = (v - cy) * inverse_fy
        # The terms of m @ (ray_x, ray_y, 1) * d that do not change along an image row.
        row_col = m[0, 1] * ray_y + m[0, 2]
        row_row = m[1, 1] * ray_y + m[1, 2]
        row_height = m[2, 1] * ray_y + m[2, 2]
        base = v * image_cols
        for u in range(image_cols):
            d = flat[base + u]
            if not (d > 0.0):  # also rejects NaN
                continue
            ray_x = (u - cx) * inverse_fx
            height = (m[2, 0] * ray_x + row_height) * d + m[2, 3]
            col = (m[0, 0] * ray_x + row_col) * d + m[0, 3]
            row = (m[1, 0] * ray_x + row_row) * d + m[1, 3]
            if height >= low and height <= high and col >= 0.0 and col < cols and row >= 0.0 and row < rows:
                cell = int(row) * cols + int(col)
                if height > best[cell]:
                    best[cell] = height
                    winner[cell] = base + u


def _keep_highest(cell, height, index, best, winner) -> None:
    """Per cell of ``cell`` (n,) int64, the highest of ``height`` (n,) float64 where it beats ``best``,
    the first ``index`` among equal heights: the loops' rule, vectorised (``best``/``winner`` in place)."""
    order = np.lexsort((index, -height, cell))  # by cell, then highest first, then first index
    cell, height, index = cell[order], height[order], index[order]
    first = np.ones(len(cell), bool)
    first[1:] = cell[1:] != cell[:-1]
    cell, height, index = cell[first], height[first], index[first]
    better = height > best[cell]
    best[cell[better]] = height[better]
    winner[cell[better]] = index[better]


def _inside(height, col, row, rows, cols, low, high) -> np.ndarray:
    with np.errstate(invalid="ignore"):  # NaN fails every test, as in the loops
        return (height >= low) & (height <= high) & (col >= 0.0) & (col < cols) & (row >= 0.0) & (row < rows)


def _zbuffer_points_numpy(points, projection, rows, cols, low, high, best, winner):
    """:func:`_zbuffer_points_py` vectorised: the same float64 operations in the same order."""
    m, (x, y, z) = projection, np.asarray(points, dtype=np.float64).T
    height = m[2, 0] * x + m[2, 1] * y + m[2, 2] * z + m[2, 3]
    col = m[0, 0] * x + m[0, 1] * y + m[0, 2] * z + m[0, 3]
    row = m[1, 0] * x + m[1, 1] * y + m[1, 2] * z + m[1, 3]
    index = np.flatnonzero(_inside(height, col, row, rows, cols, low, high))
    cell = row[index].astype(np.int64) * cols + col[index].astype(np.int64)
    _keep_highest(cell, height[index], index, best, winner)


def _zbuffer_depth_numpy(depth, fx, fy, cx, cy, projection, rows, cols, low, high, best, winner):
    """:func:`_zbuffer_depth_py` vectorised: the same float64 operations in the same order."""
    m, (image_rows, image_cols) = projection, depth.shape
    d = depth.astype(np.float64)
    ray_y = ((np.arange(image_rows) - cy) * (1.0 / fy))[:, None]
    ray_x = ((np.arange(image_cols) - cx) * (1.0 / fx))[None, :]
    height = (m[2, 0] * ray_x + (m[2, 1] * ray_y + m[2, 2])) * d + m[2, 3]
    col = (m[0, 0] * ray_x + (m[0, 1] * ray_y + m[0, 2])) * d + m[0, 3]
    row = (m[1, 0] * ray_x + (m[1, 1] * ray_y + m[1, 2])) * d + m[1, 3]
    valid = _inside(height, col, row, rows, cols, low, high) & (d > 0.0)
    index = np.flatnonzero(valid)
    height, col, row = height.ravel()[index], col.ravel()[index], row.ravel()[index]
    _keep_highest(row.astype(np.int64) * cols + col.astype(np.int64), height, index, best, winner)


# fastmath must stay off: it may assume no NaN and drop the tests that reject invalid depth.
_JIT = dict(cache=True, nogil=True, fastmath=False, boundscheck=False)
_zbuffer_points = kernel(_zbuffer_points_py, _zbuffer_points_numpy, **_JIT)
_zbuffer_depth = kernel(_zbuffer_depth_py, _zbuffer_depth_numpy, **_JIT)


def _buffers(spec: OrthoSpec) -> tuple[np.ndarray, np.ndarray]:
    rows, cols = spec.shape
    # float64 heights so that ties are decided exactly as in the float64 reference.
    return np.full(rows * cols, -np.inf, dtype=np.float64), np.full(rows * cols, -1, dtype=np.int64)


def _finish(spec: OrthoSpec, best: np.ndarray, winner: np.ndarray, colors: np.ndarray | None) -> OrthoImage:
    hit = winner >= 0
    height = np.where(hit, best, np.float32(np.nan)).astype(np.float32).reshape(spec.shape)
    color = None
    if colors is not None:
        color = np.zeros((winner.size, 3), dtype=np.uint8)
        color[hit] = np.take(colors, winner[hit], axis=0)  # 4x faster than colors[index] here
        color = color.reshape(spec.shape + (3,))
    return OrthoImage(height, spec, color)


def _check_colors(colors: np.ndarray | None, count: int) -> np.ndarray | None:
    if colors is None:
        return None
    colors = np.asarray(colors)
    if colors.shape != (count, 3):
        raise ValueError(f"colors must have shape ({count}, 3) to match the points, got {colors.shape}")
    if colors.dtype != np.uint8:
        raise ValueError(f"colors must be uint8 RGB, got {colors.dtype}")
    return colors


def render_points(points_world: np.ndarray, spec: OrthoSpec, colors: np.ndarray | None = None) -> OrthoImage:
    """Render a point cloud into an orthographic image.

    Parameters
    ----------
    points_world
        (N, 3) float [m] in the world frame; rows with NaN are ignored.
    spec
        Rectangle, resolution, height range and plane pose.
    colors
        Optional (N, 3) uint8 RGB per point.

    Raises
    ------
    ValueError
        Wrong shapes, or an empty cloud.  A cloud whose points all fall outside the rectangle is
        not an error: it gives an image that is entirely unknown.
    """
    points = np.asarray(points_world)
    if points.ndim != 2 or points.shape[1] != 3:
        raise ValueError(f"points must have shape (N, 3), got {points.shape}")
    if points.shape[0] == 0:
        raise ValueError("the point cloud is empty: nothing to render")
    colors = _check_colors(colors, points.shape[0])
    projection = _projection(invert_transform(spec.T_world_plane), spec)
    best, winner = _buffers(spec)
    rows, cols = spec.shape
    low, high = spec.height_range
    if points.dtype not in (np.float32, np.float64):  # the kernel is compiled for both: no copy
        points = points.astype(np.float64)
    _zbuffer_points(np.ascontiguousarray(points), projection, rows, cols, low, high, best, winner)
    return _finish(spec, best, winner, colors)


def render_depth(depth_m: np.ndarray, camera: Camera, spec: OrthoSpec, color: np.ndarray | None = None) -> OrthoImage:
    """Render a depth image straight into an orthographic image (no intermediate point cloud).

    Parameters
    ----------
    depth_m
        (H, W) float depth [m] in the camera frame (z, not ray length); NaN or <= 0 = invalid.
    camera
        Intrinsics (must match the image size) and ``T_world_cam``.
    spec
        Rectangle, resolution, height range and plane pose.
    color
        Optional (H, W, 3) uint8 RGB registered to the depth image.

    Raises
    ------
    ValueError
        Shape mismatch with the camera, or no valid depth pixel at all (checked after the fused
        pass, so that valid frames pay nothing for it).
    """
    depth_m = np.asarray(depth_m)
    camera.check_image(depth_m, "depth")
    if depth_m.ndim != 2:
        raise FrameError(f"depth must be 2-D, got shape {depth_m.shape}")
    colors = None
    if color is not None:
        color = np.asarray(color)
        camera.check_image(color, "color")
        colors = _check_colors(color.reshape(-1, color.shape[-1]) if color.ndim == 3 else color, depth_m.size)
    projection = _projection(invert_transform(spec.T_world_plane) @ camera.T_world_cam, spec)
    intr = camera.intrinsics
    best, winner = _buffers(spec)
    rows, cols = spec.shape
    low, high = spec.height_range
    _zbuffer_depth(
        np.ascontiguousarray(depth_m, dtype=np.float32),
        intr.fx,
        intr.fy,
        intr.cx,
        intr.cy,
        projection,
        rows,
        cols,
        low,
        high,
        best,
        winner,
    )
    if winner.max() < 0 and not np.any(depth_m > 0):
        raise FrameError("depth image has no valid pixel: nothing to render")
    return _finish(spec, best, winner, colors)


def zbuffer_reference(points_world: np.ndarray, spec: OrthoSpec) -> tuple[np.ndarray, np.ndarray]:
    """Slow, loop-free NumPy z-buffer: the test oracle for the compiled kernels.

    Returns the (rows, cols) float32 height (NaN unknown) and (rows, cols) int64 index of the
    winning point (-1 unknown), with the same tie rule (first index among equal heights).
    """
    rows, cols = spec.shape
    plane = spec.world_to_plane(np.asarray(points_world, dtype=np.float64))
    x, y, z = plane[:, 0], plane[:, 1], plane[:, 2]
    col = np.floor(x * spec.pixels_per_metre + cols / 2.0)
    row = np.floor(rows / 2.0 - y * spec.pixels_per_metre)
    with np.errstate(invalid="ignore"):
        keep = (
            (z >= spec.height_range[0])
            & (z <= spec.height_range[1])
            & (col >= 0)
            & (col < cols)
            & (row >= 0)
            & (row < rows)
        )
    index = np.flatnonzero(keep)
    cell = (row[keep] * cols + col[keep]).astype(np.int64)
    # Sort by cell, then by descending height, then by ascending index: the first of each cell wins.
    order = np.lexsort((index, -z[keep], cell))
    first = np.unique(cell[order], return_index=True)[1]
    height = np.full(rows * cols, np.nan, dtype=np.float32)
    winner = np.full(rows * cols, -1, dtype=np.int64)
    height[cell[order][first]] = z[keep][order][first]
    winner[cell[order][first]] = index[order][first]
    return height.reshape(rows, cols), winner.reshape(rows, cols)
