"""Options and loaders shared by the subcommands that read a frame, a gripper, a bin or a model."""

from __future__ import annotations

import argparse

from .. import config
from ..model.backend import BACKENDS, load_reward_model

__all__ = ["add_frame_arguments", "load_frame_and_bin", "load_gripper", "load_bin", "load_reward_model", "BACKENDS"]


def add_frame_arguments(parser: argparse.ArgumentParser) -> None:
    """--depth, --depth-unit, --intrinsics, --color, --pose, --bin."""
    parser.add_argument("--depth", required=True, help="depth image (.png uint16, .npy, .npz)")
    parser.add_argument(
        "--depth-unit",
        help="unit of the depth values: m, mm, 0.1mm, um, or metres per count (e.g. 0.00025); "
        "default: the camera JSON's depth_unit",
    )
    parser.add_argument(
        "--intrinsics",
        required=True,
        help="camera intrinsics: our JSON, Open3D PinholeCameraIntrinsic JSON, ROS CameraInfo YAML, 3x3 text",
    )
    parser.add_argument("--color", help="colour image (PNG/JPEG) registered to the depth")
    parser.add_argument("--pose", help="camera pose T_world_cam (JSON or 4x4 text); default: world = camera")
    parser.add_argument("--bin", help="bin JSON (inner_size, wall_height, wall_thickness, T_world_bin)")


def load_bin(path: str | None):
    """The bin in a JSON file, or the default :class:`binpick.workspace.Bin`."""
    from ..workspace import Bin

    return config.load(Bin, path) if path else Bin()


def load_gripper(path_or_preset: str | None):
    """The gripper of a preset name (``franka-hand``...), of a JSON file, or the default one."""
    from ..gripper import Gripper
    from ..gripper.presets import gripper_preset, is_preset_name

    if not path_or_preset:
        return Gripper()
    if is_preset_name(path_or_preset):
        return gripper_preset(path_or_preset)
    return config.load(Gripper, path_or_preset)


def load_frame_and_bin(args: argparse.Namespace):
    """(the RGBD frame named by the frame options, the bin of ``--bin``, the format of the intrinsics file)."""
    from ..camera.files import read_camera_file
    from ..frame import load_frame

    frame = load_frame(args.depth, args.intrinsics, args.depth_unit, args.color, args.pose)
    camera_format = read_camera_file(args.intrinsics, frame.depth.shape).format
    return frame, load_bin(args.bin), camera_format
