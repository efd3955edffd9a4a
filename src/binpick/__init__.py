"""binpick: learned 6-DoF bin picking with model-based adaptive primitives.

The layers, bottom up; each imports only the layers below it (``tests/test_architecture.py`` reads
every import in the source and checks it, circles and the size of files and functions too):

- **core** (NumPy, numba, OpenCV): :mod:`~binpick.geometry` (poses, frame conventions),
  :mod:`binpick.camera` (pinhole model, depth units, intrinsics files), :mod:`~binpick.frame` (RGBD
  frames from files), :mod:`~binpick.bags` (frames from ROS bags and MCAP files),
  :mod:`binpick.workspace` (the bin, fitting it to a frame), :mod:`binpick.ortho` (orthographic
  images), :mod:`~binpick.window` (grasp windows, the rotated batch), :mod:`binpick.gripper` (the
  gripper and its presets), :mod:`binpick.handeye` (hand-eye calibration), :mod:`binpick.lateral`
  (the controller C_bc), :mod:`binpick.cell` (the
  Cell protocol, cell ranges, cell sources, a remote cell), :mod:`binpick.view` (pictures),
  :mod:`~binpick.config` (configs as JSON), :mod:`~binpick.auth` (the HTTP endpoints' shared
  secrets), :mod:`~binpick.errors`, :mod:`~binpick.info` (versions, provenance),
  :mod:`~binpick.synthetic` (exact synthetic bins);
- :mod:`binpick.pretrained` (shipped weights), then :mod:`binpick.model` (the reward network: torch
  or ONNX Runtime, never mujoco), :mod:`binpick.sim` (the MuJoCo cell, never torch) and
  :mod:`binpick.bullet` (a second simulator written by others, PyBullet, as an evaluation cell);
- :mod:`binpick.planner` (frame -> grasps, the retry policy), :mod:`binpick.data` (the attempt store),
  :mod:`binpick.drivers` (real robots as cells: a Franka arm over franky);
- :mod:`binpick.learn` (the self-supervised loop; never the simulator: it is handed a cell source);
- :mod:`binpick.eval` (scenarios, bench, compare, report, timing, demo) and :mod:`binpick.serve`
  (the planning service; never eval);
- :mod:`binpick.cli` (``binpick ...``), which wires them together.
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
