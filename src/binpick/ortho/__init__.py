"""Orthographic RGBD images (paper Sec. III-A).

An orthographic image looks straight down the normal of a reference plane (normally the bin
floor), so that every planar grasp (x, y, a) is an affine transform of the image.  Each cell holds
the **height above the plane** [m] of the topmost surface seen in that cell (a z-buffer over the
point cloud that keeps the point nearest the orthographic viewer, i.e. the highest one), and
optionally that point's colour.  Cells that no point falls into are **unknown** (NaN): nothing is
interpolated or invented.

Pixel <-> plane coordinates (the ``plane`` frame of :mod:`binpick.geometry`), for an image of
``H`` rows and ``W`` columns at ``p`` pixels per metre::

    x = (col - (W - 1) / 2) / p          col = x * p + (W - 1) / 2
    y = ((H - 1) / 2 - row) / p          row = (H - 1) / 2 - y * p

Pixel centres sit at integer (row, col); cell (row, col) covers x in [x - 0.5/p, x + 0.5/p).  The
image is ``W = round(size_x * p)`` by ``H = round(size_y * p)`` cells.
"""

from .image import OrthoImage, OrthoSpec, fill_small_holes, plane_pose_from_points
from .render import render_depth, render_points, zbuffer_reference

__all__ = [
    "OrthoSpec",
    "OrthoImage",
    "fill_small_holes",
    "render_points",
    "render_depth",
    "zbuffer_reference",
    "plane_pose_from_points",
]
