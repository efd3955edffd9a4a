"""The picture of a fitted cell (``binpick setup``'s ``setup.png``): the fit drawn over what the camera saw.

Left, the camera's image (colour, or the depth colour-mapped) with the fitted inner floor (green)
and the rim at the fitted wall height (orange) projected into it; right, every pixel's height above
the fitted floor [m], colour-mapped from 2 cm below it to 2 cm above the rim, with the same
outlines: a wall taken for the floor, a rim on a chain of objects or a bin too small shows at a
glance.  (H, W, 3) uint8 RGB in the camera's pixels.
"""

from __future__ import annotations

import cv2
import numpy as np

from ..camera import Camera
from .draw import _titled, colorize, hstack_panels

__all__ = ["setup_picture"]

_FLOOR_COLOUR = (40, 220, 60)
_RIM_COLOUR = (255, 150, 0)


def setup_picture(frame, fit) -> np.ndarray:
    """The picture of ``fit`` (:class:`binpick.workspace.fit.WorkspaceFit`) over ``frame`` (the
    :class:`~binpick.frame.RGBDFrame` it was fitted on); see the module docstring."""
    camera = Camera(frame.camera.intrinsics, fit.T_world_cam)
    points, pixel_index = camera.depth_to_points(frame.depth, frame="world")
    heights = np.full(frame.depth.size, np.nan)
    heights[pixel_index] = points[:, 2]
    heights = heights.reshape(frame.depth.shape)
    top = max(fit.bin.wall_height, 0.03) + 0.02
    height_panel = colorize(heights, (-0.02, top))
    base = frame.color.copy() if frame.color is not None else colorize(frame.depth.astype(np.float64))
    for panel in (base, height_panel):
        _outline(panel, camera, fit.bin, 0.0, _FLOOR_COLOUR)
        if fit.bin.wall_height > 0:
            _outline(panel, camera, fit.bin, fit.bin.wall_height, _RIM_COLOUR)
    kind = "bin" if fit.walls else "table"
    return hstack_panels(
        [
            _titled(base, f"fitted {kind}: floor green" + (", rim orange" if fit.walls else "")),
            _titled(height_panel, f"height above the fitted floor, -2 to {100 * top:.0f} cm"),
        ]
    )


def _outline(panel: np.ndarray, camera: Camera, bin, height: float, colour) -> None:
    """Draw the inner rectangle of ``bin`` at ``height`` [m] above its floor (world = bin frame)."""
    half_x, half_y = 0.5 * bin.inner_size[0], 0.5 * bin.inner_size[1]
    t = np.linspace(0.0, 1.0, 40)
    edges = [
        np.column_stack([-half_x + 2 * half_x * t, np.full_like(t, -half_y)]),
        np.column_stack([np.full_like(t, half_x), -half_y + 2 * half_y * t]),
        np.column_stack([half_x - 2 * half_x * t, np.full_like(t, half_y)]),
        np.column_stack([np.full_like(t, -half_x), half_y - 2 * half_y * t]),
    ]
    corners = np.concatenate(edges)  # densely sampled: a piece behind the camera drops out, not the whole edge
    world = np.column_stack([corners, np.full(len(corners), height)])
    pixels, depth = camera.project(world)
    visible = depth > 0
    if visible.sum() < 2:
        return
    polyline = np.round(pixels[visible]).astype(np.int32).reshape(-1, 1, 2)
    cv2.polylines(panel, [polyline], True, colour, 2, cv2.LINE_AA)
