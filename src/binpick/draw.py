"""Pictures for people: colour-mapped heights and depths, side-by-side panels, PNG files.

Conventions: near (high) is bright, unknown is black, as in the authors' orthographic images.
All functions return or take (H, W, 3) uint8 RGB.
"""

from __future__ import annotations

import os
from pathlib import Path

import cv2
import numpy as np

from .errors import UsageError
from .ortho import OrthoImage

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
    the others), the line between them, and the approach direction tilted by (b, c) as a green
    arrow from the TCP (its projection onto the image plane: the paper's Fig. 5 convention).
    """
    spec = result.image.spec
    for grasp in result.grasps[:count]:
        pose = grasp.pose_plane
        colour = (230, 30, 30) if grasp.rank == 0 else (250, 160, 40)
        rotation = pose.rotation
        jaw, across = rotation[:, 0], rotation[:, 1]

        def pixel(point):
            row, col = spec.plane_to_pixel(point[0], point[1])
            return int(round((col + 0.5) * scale - 0.5)), int(round((row + 0.5) * scale - 0.5))

        centre = pose.translation
        half = 0.5 * grasp.width
        jaw_face = 0.5 * 0.02
        left, right = centre - half * jaw, centre + half * jaw
        cv2.line(picture, pixel(left), pixel(right), colour, 1, cv2.LINE_AA)
        for end in (left, right):
            cv2.line(picture, pixel(end - jaw_face * across), pixel(end + jaw_face * across), colour, 2, cv2.LINE_AA)
        tip = centre + 0.04 * rotation[:, 2]  # towards the palm; its image offset shows b and c
        cv2.arrowedLine(picture, pixel(centre), pixel(tip), (40, 200, 60), 1, cv2.LINE_AA, tipLength=0.3)
    return picture


def plan_picture(result, scale: int = 4) -> np.ndarray:
    """Colour (or height), reward heatmap and the chosen grasps side by side, as one RGB picture."""
    image = result.image
    base = image.color if image.color is not None else colorize(image.height)
    big = lambda rgb: cv2.resize(rgb, (rgb.shape[1] * scale, rgb.shape[0] * scale), interpolation=cv2.INTER_NEAREST)  # noqa: E731
    heat = colorize(reward_heatmap(result), (0.0, 1.0), cv2.COLORMAP_INFERNO)
    grasps = draw_grasps(big(base).copy(), result, scale)
    return hstack_panels([big(base), big(heat), grasps])
