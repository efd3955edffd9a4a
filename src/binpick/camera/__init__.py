"""The camera: the pinhole model, depth units and point clouds (:mod:`~binpick.camera.camera`), and
intrinsics files in the formats cameras and datasets ship (:mod:`~binpick.camera.files`)."""

from .camera import *  # noqa: F403  (the model's public names are the package's)
from .camera import __all__  # noqa: F401
