"""binpick: learned 6-DoF bin picking with model-based adaptive primitives.

The layers, bottom up (each imports only those below it; ``tests/test_layers.py`` checks it):

- core, NumPy, numba and OpenCV only: :mod:`~binpick.geometry` (poses, frame conventions),
  :mod:`~binpick.camera` (intrinsics, depth units), :mod:`~binpick.frame` (RGBD frames from files),
  :mod:`~binpick.workspace` (the bin), :mod:`~binpick.ortho` (orthographic images),
  :mod:`~binpick.window` (grasp windows, the rotated batch), :mod:`~binpick.gripper`,
  :mod:`binpick.lateral` (the controller C_bc), :mod:`~binpick.cell` (the Cell protocol),
  :mod:`~binpick.config` (configs as JSON), :mod:`~binpick.errors`, :mod:`~binpick.draw`,
  :mod:`~binpick.synthetic` (exact synthetic bins);
- :mod:`binpick.model` (the reward network: torch or ONNX Runtime, never mujoco) and
  :mod:`binpick.sim` (the MuJoCo cell, never torch);
- :mod:`~binpick.planner` (frame -> grasps), :mod:`binpick.data` (the attempt store),
  :mod:`binpick.learn` (the self-supervised loop), :mod:`binpick.eval` (scenarios, bench,
  compare, report, timing, demo);
- :mod:`binpick.cli` (``binpick ...``).  Shipped weights are in ``binpick/pretrained/``.
"""

from .lazy_exports import lazy_exports

__version__ = "0.4.0.dev0"

__getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "Bin": "workspace",
        "Camera": "camera",
        "Intrinsics": "camera",
        "OrthoImage": "ortho",
        "OrthoSpec": "ortho",
        "PlanarGrid": "window",
        "Pose": "geometry",
        "RGBDFrame": "frame",
        "crop_window": "window",
        "depth_to_metres": "camera",
        "load_frame": "frame",
        "render_depth": "ortho",
        "render_points": "ortho",
        "rotate_stack": "window",
    },
)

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
