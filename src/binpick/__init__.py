"""binpick: learned 6-DoF bin picking with model-based adaptive primitives.

The core (this package's top-level modules) needs only NumPy, numba and OpenCV:

- :mod:`binpick.geometry`  poses (x, y, z, a, b, c), the angle and frame conventions
- :mod:`binpick.camera`    pinhole intrinsics, depth units, back-projection
- :mod:`binpick.frame`     an RGBD frame and reading one from files
- :mod:`binpick.workspace` the bin
- :mod:`binpick.ortho`     orthographic RGBD images (z-buffer rendering)
- :mod:`binpick.window`    grasp windows and the pre-rotated image batch
- :mod:`binpick.draw`      pictures
- :mod:`binpick.synthetic` exact, ray-cast synthetic bin scenes

The simulator (``binpick.sim``, extra ``sim``) and the network (``binpick.model``, extra
``train`` or ``onnx``) are optional layers on top.
"""

from .camera import Camera, Intrinsics, depth_to_metres
from .frame import RGBDFrame, load_frame
from .geometry import Pose
from .ortho import OrthoImage, OrthoSpec, render_depth, render_points
from .window import PlanarGrid, crop_window, rotate_stack
from .workspace import Bin

__version__ = "0.1.0"

__all__ = [
    "Bin",
    "Camera",
    "Intrinsics",
    "OrthoImage",
    "OrthoSpec",
    "PlanarGrid",
    "Pose",
    "RGBDFrame",
    "crop_window",
    "depth_to_metres",
    "load_frame",
    "render_depth",
    "render_points",
    "rotate_stack",
    "__version__",
]
