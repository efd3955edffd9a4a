"""Frames from recordings: ROS 2 bags (sqlite3 and MCAP), bare MCAP files and ROS 1 bags, written
here with rosbags' own writers from a rendered synthetic bin, then read by ``binpick plan --bag``."""

import json

import numpy as np
import pytest

pytest.importorskip("rosbags")

from rosbags.typesys import Stores, get_typestore  # noqa: E402

from binpick import config  # noqa: E402
from binpick.bags import BagTopics, read_bag_frame  # noqa: E402
from binpick.camera import Camera, D435_640x480, look_at  # noqa: E402
from binpick.errors import FrameError  # noqa: E402
from binpick.frame import FrameWarning  # noqa: E402
from binpick.synthetic import SyntheticScene  # noqa: E402
from cli_runs import run_json  # noqa: E402


@pytest.fixture(scope="module")
def scene():
    """(the camera, depth (H, W) float32 [m] with NaN holes, colour (H, W, 3) uint8, the bin, the folder)."""
    scene = SyntheticScene.random(np.random.default_rng(5), 6)
    camera = Camera(D435_640x480, look_at((0.0, -0.1, 0.5), (0.0, 0.0, 0.0)))
    rendered = scene.render(camera)
    color = np.zeros((*rendered.depth.shape, 3), np.uint8)
    color[..., 0] = 200  # red, so that a swapped channel order shows
    return camera, rendered.depth, color, scene.bin


def _messages(store, camera, depth, color, encoding, color_shape):
    """(topic, message type, message) of one depth, one colour and one camera info, stamped 1 s."""
    types = store.types
    prefix = "sensor_msgs/msg/" if "sensor_msgs/msg/Image" in types else "sensor_msgs/"
    Image, Info = types[prefix + "Image"], types[prefix + "CameraInfo"]
    header_type = types["std_msgs/msg/Header" if prefix.endswith("msg/") else "std_msgs/Header"]
    stamp = types["builtin_interfaces/msg/Time"](sec=1, nanosec=0)
    header = header_type(
        **({"seq": 0} if "seq" in header_type.__dataclass_fields__ else {}), stamp=stamp, frame_id="cam"
    )
    raw = (np.nan_to_num(depth, nan=0.0) * 1000).round().astype(np.uint16) if encoding == "16UC1" else depth
    rows, cols = depth.shape
    big = np.repeat(np.repeat(color, color_shape[0] // rows, 0), color_shape[1] // cols, 1)[..., ::-1]  # bgr8
    K = [camera.intrinsics.fx, 0, camera.intrinsics.cx, 0, camera.intrinsics.fy, camera.intrinsics.cy, 0, 0, 1]
    lower = "k" in Info.__dataclass_fields__  # ROS 2 spells the matrices k, d, r, p; ROS 1 K, D, R, P
    matrices = {"k" if lower else "K": np.array(K, float), "d" if lower else "D": np.zeros(5),
                "r" if lower else "R": np.eye(3).ravel(), "p" if lower else "P": np.zeros(12)}  # fmt: skip
    roi = types[prefix + "RegionOfInterest"](x_offset=0, y_offset=0, height=0, width=0, do_rectify=False)
    info = Info(header=header, height=rows, width=cols, distortion_model="plumb_bob", **matrices,
                binning_x=0, binning_y=0, roi=roi)  # fmt: skip

    def image(pixels, name):
        data = np.ascontiguousarray(pixels).view(np.uint8).ravel()
        step = data.size // pixels.shape[0]
        return Image(header=header, height=pixels.shape[0], width=pixels.shape[1], encoding=name, is_bigendian=0,
                     step=step, data=data)  # fmt: skip

    return [
        ("/camera/depth/image_rect_raw", Image.__msgtype__, image(raw, encoding)),
        ("/camera/color/image_raw", Image.__msgtype__, image(big, "bgr8")),
        ("/camera/depth/camera_info", Info.__msgtype__, info),
    ]


def write_bag(path, kind, scene, encoding="16UC1", color_shape=(480, 640)):
    """A recording of ``kind`` (``sqlite3``, ``mcap``, ``ros1``) at ``path``; returns the path to give --bag."""
    camera, depth, color, _ = scene
    if kind == "ros1":
        from rosbags.rosbag1 import Writer

        store = get_typestore(Stores.ROS1_NOETIC)
        with Writer(path) as writer:
            for topic, msgtype, message in _messages(store, camera, depth, color, encoding, color_shape):
                connection = writer.add_connection(topic, msgtype, typestore=store)
                writer.write(connection, 1_000_000_000, store.serialize_ros1(message, msgtype))
        return path
    from rosbags.rosbag2 import StoragePlugin, Writer

    store = get_typestore(Stores.ROS2_HUMBLE)
    plugin = StoragePlugin.MCAP if kind == "mcap" else StoragePlugin.SQLITE3
    with Writer(path, version=8, storage_plugin=plugin) as writer:
        for topic, msgtype, message in _messages(store, camera, depth, color, encoding, color_shape):
            connection = writer.add_connection(topic, msgtype, typestore=store)
            writer.write(connection, 1_000_000_000, store.serialize_cdr(message, msgtype))
    return path / "bag.mcap" if kind == "mcap" else path


@pytest.mark.parametrize("kind", ["sqlite3", "mcap", "ros1"])
def test_each_recording_gives_the_frame_it_recorded(kind, scene, tmp_path):
    camera, depth, _, _ = scene
    path = write_bag(tmp_path / ("bag.bag" if kind == "ros1" else "bag"), kind, scene)
    if kind == "mcap":
        (tmp_path / "bag" / "metadata.yaml").unlink()  # a bare .mcap file, as other recorders write them
    read = read_bag_frame(path)
    assert read.topics == BagTopics(
        "/camera/depth/image_rect_raw", "/camera/color/image_raw", "/camera/depth/camera_info"
    )
    assert read.frame.camera.intrinsics == camera.intrinsics and read.depth_encoding == "16UC1"
    known = np.isfinite(depth)
    assert np.array_equal(np.isfinite(read.frame.depth), known)
    assert np.abs(read.frame.depth[known] - depth[known]).max() <= 0.0005  # millimetre counts
    assert read.frame.color[0, 0].tolist() == [200, 0, 0]  # bgr8 turned into RGB


def test_float_depth_and_a_colour_stream_of_twice_the_resolution(scene, tmp_path):
    _, depth, _, _ = scene
    with pytest.warns(FrameWarning, match="1280x960, the depth 640x480: resized"):
        read = read_bag_frame(write_bag(tmp_path / "bag", "sqlite3", scene, "32FC1", (960, 1280)))
    known = np.isfinite(depth)
    assert np.allclose(read.frame.depth[known], depth[known]) and read.frame.color.shape == (480, 640, 3)
    assert any("resized" in warning for warning in read.frame.warnings)


@pytest.mark.filterwarnings("ignore::binpick.frame.FrameWarning")
def test_plan_and_setup_read_a_bag(scene, tmp_path):
    camera, _, _, bin = scene
    bag = write_bag(tmp_path / "bag", "mcap", scene, color_shape=(960, 1280))
    (tmp_path / "pose.json").write_text(json.dumps({"T_world_cam": camera.T_world_cam.tolist()}))
    config.save(bin, tmp_path / "bin.json")
    plan = run_json(["plan", "--bag", bag, "--pose", tmp_path / "pose.json", "--bin", tmp_path / "bin.json",
                     "--model", "heuristic"])  # fmt: skip
    assert plan["grasps"] and plan["camera_format"] == "ROS CameraInfo (/camera/depth/camera_info in the bag)"
    assert any("resized to the depth's" in warning for warning in plan["warnings"])  # the plan JSON says so
    fitted = run_json(["setup", "--bag", bag, "--out", tmp_path / "cell"])
    assert fitted["walls"]


def test_wrong_topics_and_indices_are_one_line_errors(scene, tmp_path):
    bag = write_bag(tmp_path / "bag", "sqlite3", scene)
    with pytest.raises(FrameError, match="no depth image topic '/nothing'"):
        read_bag_frame(bag, BagTopics(depth="/nothing"))
    with pytest.raises(FrameError, match="holds 1 images"):
        read_bag_frame(bag, index=3)
    with pytest.raises(FrameError, match="not a readable bag"):
        read_bag_frame(tmp_path / "bag" / "metadata.yaml")
