"""Options and loaders shared by the subcommands that read a frame, a gripper, a bin or a model."""

from __future__ import annotations

import argparse

from .. import config
from ..errors import UsageError
from ..model.backend import BACKENDS, load_reward_model

BACKEND_HELP = (
    "auto: ONNX Runtime where installed, with the 8-bit split network on CPUs with VNNI where the model "
    "has one; onnx: ONNX Runtime, 32-bit; torch"
)

__all__ = [
    "add_frame_arguments",
    "load_frame_and_bin",
    "load_frame_of",
    "load_gripper",
    "load_bin",
    "load_reward_model",
    "BACKENDS",
]


def add_frame_arguments(parser: argparse.ArgumentParser, placed: bool = True) -> None:
    """--depth, --depth-unit, --intrinsics, --color (or --bag and its topics), and with ``placed``
    --pose and --bin."""
    parser.add_argument("--depth", help="depth image (.png uint16, .npy, .npz); or give --bag")
    parser.add_argument(
        "--depth-unit",
        help="unit of the depth values: m, mm, 0.1mm, um, or metres per count (e.g. 0.00025); "
        "default: the camera JSON's depth_unit",
    )
    parser.add_argument(
        "--intrinsics",
        help="camera intrinsics: our JSON, Open3D PinholeCameraIntrinsic JSON, ROS CameraInfo YAML, "
        "autolab .intr, MATLAB meta.mat, 3x3 text",
    )
    parser.add_argument("--color", help="colour image (PNG/JPEG) registered to the depth")
    bag = parser.add_argument_group("recordings (instead of --depth, --intrinsics, --color)")
    bag.add_argument("--bag", help="a ROS 2 bag folder, an .mcap or a ROS 1 .bag file (needs binpick[ros])")
    bag.add_argument("--depth-topic", help="its depth Image topic (default: the only depth image topic)")
    bag.add_argument("--color-topic", help="its colour Image or CompressedImage topic (default: beside the depth)")
    bag.add_argument("--info-topic", help="its CameraInfo topic (default: beside the depth)")
    bag.add_argument("--bag-index", type=int, default=0, help="which depth image of the bag, from 0 (default 0)")
    if placed:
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
    frame, camera_format = load_frame_of(args)
    return frame, load_bin(args.bin), camera_format


def load_frame_of(args: argparse.Namespace):
    """(the RGBD frame of the frame options: files or a recording, where the camera's intrinsics came from)."""
    from ..camera.files import read_camera_file
    from ..frame import load_frame, read_pose

    pose = getattr(args, "pose", None)
    if args.bag:
        given = [flag for flag, value in (("--depth", args.depth), ("--intrinsics", args.intrinsics)) if value]
        if given or args.color:
            raise UsageError(f"--bag holds the frame: leave out {', '.join(given + ['--color'] * bool(args.color))}")
        from ..bags import BagTopics, read_bag_frame

        topics = BagTopics(args.depth_topic, args.color_topic, args.info_topic)
        read = read_bag_frame(args.bag, topics, args.bag_index, args.depth_unit, read_pose(pose) if pose else None)
        return read.frame, f"ROS CameraInfo ({read.topics.camera_info} in the bag)"
    missing = [flag for flag, value in (("--depth", args.depth), ("--intrinsics", args.intrinsics)) if not value]
    if missing:
        raise UsageError(f"give {' and '.join(missing)} (or a recording: --bag FILE)")
    frame = load_frame(args.depth, args.intrinsics, args.depth_unit, args.color, pose)
    return frame, read_camera_file(args.intrinsics, frame.depth.shape).format
