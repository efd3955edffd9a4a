"""Pictures for people: colour-mapped heights and depths, side-by-side panels, PNG files.

Conventions: near (high) is bright, unknown is black, as in the authors' orthographic images.
All functions return or take (H, W, 3) uint8 RGB.
"""

from __future__ import annotations

import os
from pathlib import Path

import cv2
import numpy as np

from ..errors import UsageError
from ..ortho import OrthoImage

__all__ = ["colorize", "ortho_panel", "write_png", "hstack_panels", "reward_heatmap", "draw_grasps", "plan_picture"]


def colorize(
    values: np.ndarray, value_range: tuple[float, float] | None = None, colormap: int = cv2.COLORMAP_TURBO
) -> np.ndarray:
    """(H, W) float values -> (H, W, 3) uint8 RGB; high values bright, NaN black.

    ``value_range`` (low, high) fixes the mapping; by default the finite values' 1st-99th
    percentiles, so one outlier does not wash out the picture.
    """
    values = np.asarray(values, dtype=np.float64)
    if values.ndim != 2:
        raise ValueError(f"expected a 2-D array, got shape {values.shape}")
    known = np.isfinite(values)
    if value_range is None:
        if known.any():
            low, high = np.percentile(values[known], [1, 99])
        else:
            low, high = 0.0, 1.0
    else:
        low, high = value_range
    scale = max(high - low, 1e-12)
    level = np.zeros(values.shape, dtype=np.uint8)
    level[known] = np.clip((values[known] - low) / scale * 255.0, 0, 255).astype(np.uint8)
    rgb = cv2.cvtColor(cv2.applyColorMap(level, colormap), cv2.COLOR_BGR2RGB)
    rgb[~known] = 0
    return rgb


def ortho_panel(image: OrthoImage) -> np.ndarray:
    """The orthographic image as one picture: colour (if any) beside the colour-mapped height."""
    height_rgb = colorize(image.height, image.spec.height_range if not image.known.any() else None)
    panels = [image.color, height_rgb] if image.color is not None else [height_rgb]
    return hstack_panels(panels)


def hstack_panels(panels: list[np.ndarray], gap: int = 4) -> np.ndarray:
    """Place (H_i, W_i, 3) uint8 panels side by side on a white background, tops aligned."""
    height = max(p.shape[0] for p in panels)
    width = sum(p.shape[1] for p in panels) + gap * (len(panels) - 1)
    canvas = np.full((height, width, 3), 255, dtype=np.uint8)
    col = 0
    for panel in panels:
        canvas[: panel.shape[0], col : col + panel.shape[1]] = panel
        col += panel.shape[1] + gap
    return canvas


def write_png(path: str | os.PathLike, rgb: np.ndarray, scale: int = 1) -> Path:
    """Write (H, W, 3) uint8 RGB (or (H, W) uint8) as PNG, optionally enlarged ``scale`` times."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    rgb = np.asarray(rgb)
    if rgb.dtype != np.uint8:
        raise ValueError(f"PNG pictures must be uint8, got {rgb.dtype}")
    if scale > 1:
        rgb = cv2.resize(rgb, (rgb.shape[1] * scale, rgb.shape[0] * scale), interpolation=cv2.INTER_NEAREST)
    bgr = cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR) if rgb.ndim == 3 else rgb
    if not cv2.imwrite(str(path), bgr):
        raise UsageError(
            f"{path}: could not write the picture (check that its folder is writable and the name ends in .png)"
        )
    return path


def reward_heatmap(result) -> np.ndarray:
    """(rows, cols) float32: per orthographic cell, the best reward of any planar grasp centred there.

    ``result`` is a :class:`binpick.planner.PlanResult`; cells no grasp is centred on are NaN.
    """
    image, grid, rewards = result.image, result.grid, result.rewards
    spec = image.spec
    k, i, j = np.indices(grid.shape)
    x, y, _ = grid.pose(k, i, j)
    rows, cols = spec.plane_to_pixel(x, y)
    rows, cols = np.rint(rows).astype(int), np.rint(cols).astype(int)
    inside = (rows >= 0) & (rows < spec.shape[0]) & (cols >= 0) & (cols < spec.shape[1])
    best = rewards.max(axis=1)  # over primitives
    inside &= result.allowed  # only grasps the planner may choose
    heat = np.full(spec.shape, -np.inf, dtype=np.float32)
    np.maximum.at(heat, (rows[inside], cols[inside]), best[inside])
    heat[~np.isfinite(heat)] = np.nan
    return heat


def draw_grasps(picture: np.ndarray, result, scale: int, count: int | None = None) -> np.ndarray:
    """Draw the planned grasps onto an orthographic picture enlarged ``scale`` times (in place).

    Each grasp: the two jaws as bars at +-d_m / 2 along the jaw axis (red for the best, orange for
    the others), the line between them, its rank (1 = best) beside the first jaw, and the approach
    direction tilted by (b, c) as a green arrow from the TCP (its projection onto the image plane:
    the paper's Fig. 5 convention; a planar grasp shows only the arrow's head).
    """
    spec = result.image.spec

    def pixel(point):
        row, col = spec.plane_to_pixel(point[0], point[1])
        return int(round((col + 0.5) * scale - 0.5)), int(round((row + 0.5) * scale - 0.5))

    for grasp in reversed(result.grasps[:count]):  # the best drawn last, on top
        pose = grasp.pose_plane
        colour = (230, 30, 30) if grasp.rank == 0 else (250, 160, 40)
        rotation = pose.rotation
        jaw, across, centre = rotation[:, 0], rotation[:, 1], pose.translation
        left, right = centre - 0.5 * grasp.width * jaw, centre + 0.5 * grasp.width * jaw
        cv2.line(picture, pixel(left), pixel(right), colour, 2, cv2.LINE_AA)
        for end in (left, right):
            cv2.line(picture, pixel(end - 0.01 * across), pixel(end + 0.01 * across), colour, 3, cv2.LINE_AA)
        tip = centre + 0.06 * rotation[:, 2]  # towards the palm; its image offset shows b and c
        cv2.arrowedLine(picture, pixel(centre), pixel(tip), (40, 200, 60), 2, cv2.LINE_AA, tipLength=0.3)
        _label(picture, str(grasp.rank + 1), pixel(left + 0.012 * across), colour)
    return picture


def _label(picture: np.ndarray, text: str, at: tuple[int, int], colour, size: float = 0.5) -> None:
    """``text`` at pixel ``at`` (x, y), in ``colour`` with a dark outline so that it reads on any background."""
    cv2.putText(picture, text, at, cv2.FONT_HERSHEY_SIMPLEX, size, (0, 0, 0), 3, cv2.LINE_AA)
    cv2.putText(picture, text, at, cv2.FONT_HERSHEY_SIMPLEX, size, colour, 1, cv2.LINE_AA)


def _titled(panel: np.ndarray, title: str) -> np.ndarray:
    """``panel`` with a white 24 px title bar on top."""
    bar = np.full((24, panel.shape[1], 3), 255, dtype=np.uint8)
    cv2.putText(bar, title, (4, 17), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (20, 20, 20), 1, cv2.LINE_AA)
    return np.concatenate([bar, panel])


def _colour_bar(height: int, colormap: int, width: int = 46) -> np.ndarray:
    """A vertical (height, width, 3) scale of ``colormap`` from 1 (top) to 0, with ticks 0, 0.5, 1."""
    values = np.linspace(1.0, 0.0, height)[:, None].repeat(12, axis=1)
    bar = np.full((height, width, 3), 255, dtype=np.uint8)
    bar[:, :12] = colorize(values, (0.0, 1.0), colormap)
    for value in (1.0, 0.5, 0.0):
        row = int(round((1.0 - value) * (height - 1)))
        cv2.putText(
            bar,
            f"{value:g}",
            (15, min(max(row + 4, 10), height - 2)),
            cv2.FONT_HERSHEY_SIMPLEX,
            0.4,
            (20, 20, 20),
            1,
            cv2.LINE_AA,
        )
    return bar


def plan_picture(result, scale: int = 4) -> np.ndarray:
    """Colour (or height), the reward heatmap with its scale, and every returned grasp, numbered by
    rank, side by side with titles, as one RGB picture."""
    image = result.image
    base = image.color if image.color is not None else colorize(image.height)
    size = (base.shape[1] * scale, base.shape[0] * scale)
    smooth = cv2.resize(base, size, interpolation=cv2.INTER_LINEAR)
    heat = cv2.resize(
        colorize(reward_heatmap(result), (0.0, 1.0), cv2.COLORMAP_INFERNO), size, interpolation=cv2.INTER_NEAREST
    )
    heat = np.concatenate([heat, _colour_bar(heat.shape[0], cv2.COLORMAP_INFERNO)], axis=1)
    grasps = draw_grasps(smooth.copy(), result, scale)
    return hstack_panels(
        [
            _titled(smooth, "orthographic image"),
            _titled(heat, "reward (best primitive per cell)"),
            _titled(
                grasps,
                f"{len(result.grasps)} grasp{'' if len(result.grasps) == 1 else 's'} (1 = best), approach in green",
            ),
        ]
    )
