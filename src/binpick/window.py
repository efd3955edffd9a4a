"""Grasp windows s' and the batch of pre-rotated images (paper Sec. III-A and III-D).

A *window* is the part of an orthographic image that one planar grasp (x, y, a) sees: a square of
``size`` pixels centred on (x, y), rotated by a, resampled in the **grasp frame** so that window
columns run along the jaw axis x_grasp and window rows run along -y_grasp (image convention: row
index grows downwards).  Window pixel (r, c) of a size-S window shows the plane point

    (x, y) + Rz(a) @ ((c - (S-1)/2) / p,  ((S-1)/2 - r) / p)

with ``p`` pixels per metre.  The network is trained on such windows.

At inference the network slides over N pre-rotated images instead: rotated image k is simply a
large window (side ``image_size``) centred on a fixed point for angle a_k, so that the network's
output cell (k, i, j) *is* the window of a planar grasp.  :class:`PlanarGrid` converts exactly
between output indices and planar grasps (x, y, a) for any output stride.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from .errors import ConfigError
from .ortho import OrthoSpec

__all__ = ["crop_window", "window_affine", "PlanarGrid", "rotate_stack", "default_angles"]

_CV_CHANNEL_LIMIT = 4  # cv2.warpAffine resamples at most 4 channels in one call


def window_affine(row0: float, col0: float, a: float, size: int | tuple[int, int]) -> np.ndarray:
    """(2, 3) float64 affine map from window pixel (col', row') to image pixel (col, row).

    ``(row0, col0)`` is the continuous image position of the window centre, ``a`` [rad] the grasp
    angle, ``size`` the window side [px] or (rows, cols).  Derivation: image x grows with col and
    y with -row, so a rotation Rz(a) of plane vectors is, in (col, row) pixel offsets,
    [[cos a, sin a], [-sin a, cos a]].
    """
    rows, cols = (size, size) if isinstance(size, (int, np.integer)) else size
    ca, sa = math.cos(a), math.sin(a)
    half_rows, half_cols = (rows - 1) / 2.0, (cols - 1) / 2.0
    return np.array(
        [
            [ca, sa, col0 - ca * half_cols - sa * half_rows],
            [-sa, ca, row0 + sa * half_cols - ca * half_rows],
        ]
    )


def _warp(
    image: np.ndarray, affine: np.ndarray, size, interpolation: int, fill: float, out: np.ndarray | None = None
) -> np.ndarray:
    """``image`` resampled through ``affine`` (output pixel -> input pixel) into ``size`` px, written
    into ``out`` (C-contiguous, the result's shape) where given and the channels allow one call."""
    rows, cols = (size, size) if isinstance(size, (int, np.integer)) else size
    flags = interpolation | cv2.WARP_INVERSE_MAP
    if image.ndim == 3 and image.shape[2] > _CV_CHANNEL_LIMIT:
        parts = [
            _warp(image[:, :, i : i + _CV_CHANNEL_LIMIT], affine, size, interpolation, fill)
            for i in range(0, image.shape[2], _CV_CHANNEL_LIMIT)
        ]
        result = np.concatenate([p if p.ndim == 3 else p[:, :, None] for p in parts], axis=2)
        if out is None:
            return result
        out[...] = result
        return out
    direct = out is not None and (image.ndim == 2 or image.shape[2] > 1)  # cv2 would drop a channel axis of 1
    out = cv2.warpAffine(
        image,
        affine,
        (int(cols), int(rows)),
        dst=out if direct else None,
        flags=flags,
        borderMode=cv2.BORDER_CONSTANT,
        borderValue=(fill,) * 4,
    )
    if image.ndim == 3 and out.ndim == 2:  # cv2 drops a trailing channel axis of length 1
        out = out[:, :, None]
    return out


def _check_image(image: np.ndarray, spec: OrthoSpec) -> np.ndarray:
    image = np.asarray(image)
    if image.ndim not in (2, 3) or image.shape[:2] != spec.shape:
        raise ValueError(f"image must be (rows, cols[, channels]) with rows, cols = {spec.shape}, got {image.shape}")
    if image.dtype not in (np.float32, np.uint8):
        image = image.astype(np.float32)
    return np.ascontiguousarray(image)


def crop_window(
    image: np.ndarray,
    spec: OrthoSpec,
    x: float,
    y: float,
    a: float,
    size: int | tuple[int, int],
    interpolation: str = "linear",
    fill: float = np.nan,
) -> np.ndarray:
    """The window s' of a planar grasp.

    Parameters
    ----------
    image
        (rows, cols) or (rows, cols, C) float32 or uint8 orthographic image laid out by ``spec``
        (for example ``OrthoImage.height``).
    spec
        The image's :class:`~binpick.ortho.OrthoSpec` (for the pixel <-> metre mapping).
    x, y
        Window centre in the plane frame [m].
    a
        Grasp angle [rad] about the plane normal.
    size
        Side of the square window [px] (paper: 32), or (rows, cols) for a rectangle (rows along
        -y_grasp, columns along the jaw axis x_grasp).
    interpolation
        ``"linear"`` (bilinear; a NaN neighbour makes the sample NaN, so unknown stays unknown)
        or ``"nearest"``.
    fill
        Value for samples outside the image (default NaN: unknown).

    Returns
    -------
    (rows, cols) or (rows, cols, C) array of the image's dtype, in the grasp frame (see the module
    docstring).
    """
    image = _check_image(image, spec)
    row0, col0 = spec.plane_to_pixel(x, y)
    return _warp(image, window_affine(float(row0), float(col0), a, size), size, _interpolation(interpolation), fill)


def _interpolation(name: str) -> int:
    if name == "linear":
        return cv2.INTER_LINEAR
    if name == "nearest":
        return cv2.INTER_NEAREST
    raise ValueError(f"interpolation must be 'linear' or 'nearest', got {name!r}")


def default_angles(count: int = 20, margin: float = 0.1) -> tuple[float, ...]:
    """``count`` grasp angles evenly over [-(pi/2 - margin), pi/2 - margin] [rad].

    A parallel-jaw grasp repeats after pi, so half a turn suffices.  The authors' code keeps
    ``margin`` = 0.1 rad from +-pi/2 so that a = 0 (and its twin a = +-pi/2) is not duplicated;
    with an even count a = 0 is not on the grid either.
    """
    if count < 1:
        raise ConfigError(f"need at least one angle, got {count}")
    if count == 1:
        return (0.0,)
    half = math.pi / 2.0 - margin
    return tuple(float(v) for v in np.linspace(-half, half, count))


@dataclass(frozen=True)
class PlanarGrid:
    """The discrete set of planar grasps that one network pass evaluates.

    Attributes
    ----------
    angles
        Grasp angles a_k [rad], one per rotated image.
    image_size
        Side S of each rotated image [px] (paper: 110).
    window_size
        Side w of the network's receptive field, i.e. the training window [px] (paper: 32).
    stride
        Output stride s of the fully convolutional network (paper: 1; the authors' nets: 2).
    pixels_per_metre
        Resolution of the orthographic image and of the rotated images [px/m].
    centre
        Plane point (x, y) [m] about which the images are rotated (their common centre).

    Output cell (k, i, j) of a network with valid convolutions sees rotated-image pixels
    [i*s, i*s + w) x [j*s, j*s + w); its planar grasp is the centre of that window.
    """

    angles: tuple[float, ...]
    image_size: int
    window_size: int
    pixels_per_metre: float
    stride: int = 1
    centre: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        if not self.angles:
            raise ConfigError("the grid needs at least one angle")
        if self.window_size < 1 or self.image_size < self.window_size:
            raise ConfigError(f"need 1 <= window_size <= image_size, got {self.window_size}, {self.image_size}")
        if self.stride < 1:
            raise ConfigError(f"stride must be >= 1, got {self.stride}")
        if not self.pixels_per_metre > 0:
            raise ConfigError("pixels_per_metre must be positive")
        object.__setattr__(self, "angles", tuple(float(a) for a in self.angles))
        object.__setattr__(self, "centre", tuple(float(c) for c in self.centre))

    @property
    def output_size(self) -> int:
        """Side of the network's output map per rotation: (S - w) // s + 1."""
        return (self.image_size - self.window_size) // self.stride + 1

    @property
    def shape(self) -> tuple[int, int, int]:
        """(rotations, rows, cols) of the output map (a primitive axis comes on top of this)."""
        n = self.output_size
        return (len(self.angles), n, n)

    def _window_centre_offset(self, index) -> np.ndarray:
        """Offset [px] of an output row/col's window centre from the rotated image's centre."""
        return np.asarray(index, dtype=float) * self.stride + (self.window_size - 1) / 2.0 - (self.image_size - 1) / 2.0

    def pose(self, k, i, j) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Planar grasps (x [m], y [m], a [rad]) of output cells (k, i, j) (int arrays, any shape)."""
        a = np.asarray(self.angles)[np.asarray(k)]
        grasp_x = self._window_centre_offset(j) / self.pixels_per_metre
        grasp_y = -self._window_centre_offset(i) / self.pixels_per_metre
        ca, sa = np.cos(a), np.sin(a)
        x = self.centre[0] + ca * grasp_x - sa * grasp_y
        y = self.centre[1] + sa * grasp_x + ca * grasp_y
        return x, y, a

    def nearest_angle(self, a) -> tuple[np.ndarray, np.ndarray]:
        """Index k of the grid angle nearest to ``a`` modulo pi (jaw symmetry), and that angle."""
        angles = np.asarray(self.angles)
        a = np.asarray(a, dtype=float)
        difference = (a[..., None] - angles + math.pi / 2.0) % math.pi - math.pi / 2.0
        k = np.abs(difference).argmin(axis=-1)
        return k, angles[k]

    def index(self, x, y, a) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Nearest output cell (k, i, j) of planar grasps (x, y, a); also a bool ``inside`` mask.

        ``a`` is matched modulo pi.  Cells outside the output map are clipped onto it and flagged
        False in ``inside``.
        """
        k, angle = self.nearest_angle(a)
        dx = np.asarray(x, dtype=float) - self.centre[0]
        dy = np.asarray(y, dtype=float) - self.centre[1]
        ca, sa = np.cos(angle), np.sin(angle)
        grasp_x = (ca * dx + sa * dy) * self.pixels_per_metre
        grasp_y = (-sa * dx + ca * dy) * self.pixels_per_metre
        base = (self.image_size - 1) / 2.0 - (self.window_size - 1) / 2.0
        j = np.rint((grasp_x + base) / self.stride).astype(np.int64)
        i = np.rint((-grasp_y + base) / self.stride).astype(np.int64)
        n = self.output_size
        inside = (i >= 0) & (i < n) & (j >= 0) & (j < n)
        return k, np.clip(i, 0, n - 1), np.clip(j, 0, n - 1), inside


def rotate_stack(
    image: np.ndarray,
    spec: OrthoSpec,
    grid: PlanarGrid,
    interpolation: str = "linear",
    fill: float = np.nan,
) -> np.ndarray:
    """The N pre-rotated images that the network consumes in one batch.

    Parameters
    ----------
    image
        (rows, cols) or (rows, cols, C) orthographic image laid out by ``spec``.  Its resolution
        must equal ``grid.pixels_per_metre``.
    spec, grid
        Image layout and the grid of planar grasps.
    interpolation, fill
        As in :func:`crop_window`.

    Returns
    -------
    (N, S, S) or (N, S, S, C) array, image k being the window of side S = ``grid.image_size``
    centred on ``grid.centre`` at angle ``grid.angles[k]``.
    """
    if not math.isclose(spec.pixels_per_metre, grid.pixels_per_metre, rel_tol=1e-9):
        raise ValueError(
            f"image resolution {spec.pixels_per_metre} px/m differs from the grid's {grid.pixels_per_metre} px/m"
        )
    image = _check_image(image, spec)
    row0, col0 = spec.plane_to_pixel(*grid.centre)
    mode = _interpolation(interpolation)
    size = grid.image_size
    stack = np.empty((len(grid.angles), size, size) + image.shape[2:], dtype=image.dtype)
    for k, a in enumerate(grid.angles):  # each rotation written in place (no stacking copy)
        rotated = _warp(image, window_affine(float(row0), float(col0), a, size), size, mode, fill, out=stack[k])
        if not np.shares_memory(rotated, stack[k]):  # cv2 could not write in place (one channel)
            stack[k] = rotated
    return stack
