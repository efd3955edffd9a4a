"""The camera: the pinhole model, depth units and point clouds (:mod:`~binpick.camera.camera`), and
intrinsics files in the formats cameras and datasets ship (:mod:`~binpick.camera.files`)."""

from .camera import (
    PLAUSIBLE_DEPTH_RANGE,
    Camera,
    D435_640x480,
    DepthUnitError,
    Intrinsics,
    depth_scale,
    depth_to_metres,
    look_at,
)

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
