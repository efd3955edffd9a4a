"""Pinhole camera model, depth units, and depth images to point clouds.

The camera frame is OpenCV's optical frame (x right, y down, z forward, see
:mod:`binpick.geometry`).  A depth value is the z coordinate of the surface point in that frame
(not the distance along the ray), which is what RealSense, Kinect and MuJoCo's depth buffer give.

Depth units are never guessed: the caller names them (``"m"``, ``"mm"``, ``"0.1mm"`` for
RealSense SR300/ARC data, ``"um"``, or a number of metres per count such as ``"0.00025"``), and
:func:`depth_to_metres` refuses a unit that makes the image implausible (for example a uint16 PNG
read as metres, or a float image in millimetres read as metres).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from ..errors import ConfigError, DepthUnitError, FrameError
from ..geometry import as_transform, invert_transform

__all__ = [
    "Intrinsics",
    "Camera",
    "DepthUnitError",
    "depth_scale",
    "depth_to_metres",
    "PLAUSIBLE_DEPTH_RANGE",
    "D435_640x480",
    "look_at",
]

PLAUSIBLE_DEPTH_RANGE = (0.05, 20.0)
"""(near, far) [m]: the median valid depth of any real or simulated RGBD frame lies in here.
A median outside means the unit is wrong (a factor of 1000 puts it far outside)."""

_NAMED_UNITS = {"m": 1.0, "cm": 1e-2, "mm": 1e-3, "0.1mm": 1e-4, "100um": 1e-4, "um": 1e-6}


def depth_scale(unit: str | float) -> float:
    """Metres per depth count for a unit name (``m``, ``cm``, ``mm``, ``0.1mm``, ``um``) or number."""
    if isinstance(unit, (int, float)) and not isinstance(unit, bool):
        scale = float(unit)
    elif isinstance(unit, str) and unit.strip().lower() in _NAMED_UNITS:
        scale = _NAMED_UNITS[unit.strip().lower()]
    else:
        try:
            scale = float(unit)
        except (TypeError, ValueError):
            raise DepthUnitError(
                f"unknown depth unit {unit!r}; use one of {sorted(_NAMED_UNITS)} or metres per count "
                "as a number (e.g. 0.001 for millimetres)"
            ) from None
    if not np.isfinite(scale) or scale <= 0.0:
        raise DepthUnitError(f"depth unit must be a positive number of metres per count, got {unit!r}")
    return scale


def depth_to_metres(depth: np.ndarray, unit: str | float) -> np.ndarray:
    """Convert a depth image to metres, marking invalid pixels.

    Parameters
    ----------
    depth
        (H, W) depth image, any integer or float dtype, in ``unit``.  0, negative, NaN and inf
        mean "no measurement".
    unit
        See :func:`depth_scale`.  Required: there is no default, because a wrong guess silently
        scales the scene by 1000.

    Returns
    -------
    (H, W) float32 depth [m], NaN where invalid.

    Raises
    ------
    ValueError
        ``depth`` is not 2-D or has no valid pixel.
    DepthUnitError
        The unit is unknown, or it makes the median valid depth fall outside
        :data:`PLAUSIBLE_DEPTH_RANGE`; the message suggests the unit that would fit.
    """
    depth = np.asarray(depth)
    if depth.ndim != 2:
        raise FrameError(f"depth image must be 2-D (H, W), got shape {depth.shape}")
    if not (np.issubdtype(depth.dtype, np.integer) or np.issubdtype(depth.dtype, np.floating)):
        raise FrameError(f"depth image must be numeric, got dtype {depth.dtype}")
    scale = depth_scale(unit)
    if np.issubdtype(depth.dtype, np.integer) and scale >= 1e-2:
        raise DepthUnitError(
            f"an integer depth image in unit {unit!r} would have steps of {scale} m; integer depth "
            "images are usually millimetres ('mm') or 0.1 mm ('0.1mm')"
        )
    metres = depth.astype(np.float32) * np.float32(scale)
    invalid = ~np.isfinite(metres) | (metres <= 0.0)
    metres[invalid] = np.nan
    if invalid.all():
        raise FrameError("depth image has no valid pixel (all zero, negative, NaN or inf)")
    median = _median_depth(metres)
    near, far = PLAUSIBLE_DEPTH_RANGE
    if not near <= median <= far:
        raw_median = median / scale
        fits = [name for name, s in _NAMED_UNITS.items() if near <= raw_median * s <= far]
        raise DepthUnitError(
            f"with unit {unit!r} the median valid depth is {median:.4g} m, outside the plausible "
            f"{near}-{far} m; units that would fit: {fits or 'none'}"
        )
    return metres


def _median_depth(metres: np.ndarray) -> float:
    """The median of the valid depths (H, W) float32 [m]; from every 4th row and column when that
    still holds enough pixels (the plausibility check needs no more; the full median costs ~1 ms)."""
    sample = metres[::4, ::4]
    if np.count_nonzero(np.isfinite(sample)) < 1000:
        sample = metres
    return float(np.nanmedian(sample))


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics of an undistorted image.

    ``fx, fy`` focal lengths and ``cx, cy`` principal point, in pixels; pixel (u, v) = (column,
    row) has its centre at integer coordinates, as in OpenCV.  ``width, height`` in pixels.
    """

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    def __post_init__(self) -> None:
        if self.width <= 0 or self.height <= 0:
            raise ConfigError(f"image size must be positive, got {self.width}x{self.height}")
        for name in ("fx", "fy", "cx", "cy"):
            if not np.isfinite(getattr(self, name)):
                raise ConfigError(f"{name} must be finite")
        if self.fx <= 0 or self.fy <= 0:
            raise ConfigError(f"focal lengths must be positive, got fx={self.fx}, fy={self.fy}")

    @property
    def K(self) -> np.ndarray:
        """Camera matrix (3, 3) float64."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def shape(self) -> tuple[int, int]:
        """(height, width) of images from this camera."""
        return (self.height, self.width)

    @classmethod
    def from_matrix(cls, K, width: int, height: int) -> "Intrinsics":
        """From a 3x3 camera matrix; skew must be zero."""
        K = np.asarray(K, dtype=float)
        if K.shape != (3, 3):
            raise FrameError(f"camera matrix must be 3x3, got shape {K.shape}")
        if abs(K[0, 1]) > 1e-9 or not np.allclose(K[2], [0, 0, 1]):
            raise FrameError(f"camera matrix must be [[fx,0,cx],[0,fy,cy],[0,0,1]], got {K.tolist()}")
        return cls(int(width), int(height), float(K[0, 0]), float(K[1, 1]), float(K[0, 2]), float(K[1, 2]))

    @classmethod
    def from_fov(cls, width: int, height: int, vertical_fov: float) -> "Intrinsics":
        """Square pixels, centred principal point, vertical field of view [rad]."""
        f = 0.5 * height / np.tan(0.5 * vertical_fov)
        return cls(width, height, f, f, (width - 1) / 2.0, (height - 1) / 2.0)

    def rays(self) -> np.ndarray:
        """Per-pixel ray directions (H, W, 3) float32 in the camera frame, scaled to z = 1."""
        u = (np.arange(self.width, dtype=np.float32) - np.float32(self.cx)) / np.float32(self.fx)
        v = (np.arange(self.height, dtype=np.float32) - np.float32(self.cy)) / np.float32(self.fy)
        rays = np.empty((self.height, self.width, 3), dtype=np.float32)
        rays[..., 0] = u[None, :]
        rays[..., 1] = v[:, None]
        rays[..., 2] = 1.0
        return rays


# RealSense D435 depth stream at 640x480: about 87 x 58 degrees field of view.
D435_640x480 = Intrinsics(640, 480, 386.0, 386.0, 319.5, 239.5)


@dataclass(frozen=True)
class Camera:
    """A calibrated camera: intrinsics and its pose ``T_world_cam`` (cam -> world, (4, 4) float64)."""

    intrinsics: Intrinsics
    T_world_cam: np.ndarray = field(default_factory=lambda: np.eye(4), compare=False)

    def __post_init__(self) -> None:
        transform = as_transform(self.T_world_cam, "T_world_cam").copy()
        transform.setflags(write=False)
        object.__setattr__(self, "T_world_cam", transform)

    @property
    def T_cam_world(self) -> np.ndarray:
        """(4, 4) float64 world -> camera."""
        return invert_transform(self.T_world_cam)

    def with_pose(self, T_world_cam: np.ndarray) -> "Camera":
        return dataclasses.replace(self, T_world_cam=T_world_cam)

    def check_image(self, image: np.ndarray, name: str = "image") -> None:
        """Raise ValueError unless ``image`` is (H, W) or (H, W, C) of this camera's size."""
        expected = self.intrinsics.shape
        if image.ndim not in (2, 3) or image.shape[:2] != expected:
            raise FrameError(
                f"{name} has shape {image.shape}, but the camera intrinsics are "
                f"{self.intrinsics.width}x{self.intrinsics.height} (expected {expected[0]} rows, "
                f"{expected[1]} columns)"
            )

    def depth_to_points(self, depth_m: np.ndarray, frame: str = "world") -> tuple[np.ndarray, np.ndarray]:
        """Back-project a depth image.

        Parameters
        ----------
        depth_m
            (H, W) float depth [m] as from :func:`depth_to_metres`; NaN marks invalid pixels.
        frame
            ``"world"`` or ``"cam"``: the frame of the returned points.

        Returns
        -------
        points
            (N, 3) float32 [m], one per valid pixel, in row-major pixel order.
        pixel_index
            (N,) int64 flat index ``row * W + col`` of each point's pixel, to look up colours.
        """
        depth_m = np.asarray(depth_m)
        self.check_image(depth_m, "depth")
        if depth_m.ndim != 2:
            raise FrameError(f"depth must be 2-D, got shape {depth_m.shape}")
        valid = np.isfinite(depth_m) & (depth_m > 0)
        pixel_index = np.flatnonzero(valid)
        z = depth_m.reshape(-1)[pixel_index].astype(np.float32)
        rays = self.intrinsics.rays().reshape(-1, 3)[pixel_index]
        points = rays * z[:, None]
        if frame == "world":
            rotation = self.T_world_cam[:3, :3].astype(np.float32)
            points = points @ rotation.T + self.T_world_cam[:3, 3].astype(np.float32)
        elif frame != "cam":
            raise ValueError(f"frame must be 'world' or 'cam', got {frame!r}")
        return points.astype(np.float32, copy=False), pixel_index

    def project(self, points_world: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Project world points (N, 3) [m] to pixel coordinates (N, 2) float64 (u, v) and depth (N,) [m]."""
        points_world = np.asarray(points_world, dtype=float).reshape(-1, 3)
        T = self.T_cam_world
        points_cam = points_world @ T[:3, :3].T + T[:3, 3]
        z = points_cam[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            u = self.intrinsics.fx * points_cam[:, 0] / z + self.intrinsics.cx
            v = self.intrinsics.fy * points_cam[:, 1] / z + self.intrinsics.cy
        return np.stack([u, v], axis=1), z


def look_at(eye_world, target_world, image_up_world=(0.0, 1.0, 0.0)) -> np.ndarray:
    """T_world_cam (4, 4) float64 of a camera at ``eye_world`` [m] looking at ``target_world`` [m].

    ``image_up_world`` is the world direction that should point up in the image (towards row 0);
    for a camera looking straight down at a bin, the default world +y points to the top of the image
    and world +x to the right, like an orthographic image of the bin.
    """
    eye = np.asarray(eye_world, dtype=float)
    forward = np.asarray(target_world, dtype=float) - eye
    if np.linalg.norm(forward) < 1e-9:
        raise ValueError("eye and target coincide")
    z_axis = forward / np.linalg.norm(forward)
    down = -np.asarray(image_up_world, dtype=float)
    y_axis = down - z_axis * (down @ z_axis)
    if np.linalg.norm(y_axis) < 1e-6:
        raise ValueError("image_up_world is parallel to the viewing direction")
    y_axis /= np.linalg.norm(y_axis)
    x_axis = np.cross(y_axis, z_axis)
    transform = np.eye(4)
    transform[:3, :3] = np.stack([x_axis, y_axis, z_axis], axis=1)
    transform[:3, 3] = eye
    return transform
