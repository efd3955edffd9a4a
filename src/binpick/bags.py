"""RGBD frames from recordings: ROS 1 bags, ROS 2 bags (sqlite3 or MCAP) and bare MCAP files.

A frame is one depth ``sensor_msgs/Image`` (encodings ``16UC1``/``mono16`` in millimetres and
``32FC1`` in metres, as REP 118 fixes them), the colour image nearest to it in time (``Image`` in
``rgb8``, ``bgr8``, ``rgba8``, ``bgra8``, ``mono8``, or a ``CompressedImage``), and the
``sensor_msgs/CameraInfo`` nearest to it (its ``k``: the depth stream's intrinsics, for a registered
pair).  Topics left out are found: the one depth-encoded image topic, the colour topic and the
camera info beside it.  Read with the optional ``rosbags`` library (``pip install binpick[ros]``).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .camera import Intrinsics
from .errors import FrameError, MissingFileError, UsageError
from .frame import RGBDFrame, assemble_frame, decode_color

__all__ = ["BagTopics", "BagFrame", "read_bag_frame", "DEPTH_ENCODINGS"]

DEPTH_ENCODINGS = {"16UC1": "mm", "mono16": "mm", "32FC1": "m"}
"""Depth image encodings and their units (REP 118)."""

_COLOR_ENCODINGS = {"rgb8": (3, [0, 1, 2]), "bgr8": (3, [2, 1, 0]), "rgba8": (4, [0, 1, 2]), "bgra8": (4, [2, 1, 0])}
_IMAGE = ("sensor_msgs/msg/Image", "sensor_msgs/Image")
_COMPRESSED = ("sensor_msgs/msg/CompressedImage", "sensor_msgs/CompressedImage")
_INFO = ("sensor_msgs/msg/CameraInfo", "sensor_msgs/CameraInfo")


@dataclass(frozen=True)
class BagTopics:
    """Which topics hold the frame; None: found in the recording (see the module docstring)."""

    depth: str | None = None
    color: str | None = None
    camera_info: str | None = None


@dataclass(frozen=True)
class BagFrame:
    """A frame read from a recording, and where it came from (topics, stamp [s], depth encoding)."""

    frame: RGBDFrame
    topics: BagTopics
    stamp: float
    depth_encoding: str


def read_bag_frame(
    path: str | os.PathLike,
    topics: BagTopics = BagTopics(),
    index: int = 0,
    depth_unit: str | float | None = None,
    T_world_cam: np.ndarray | None = None,
) -> BagFrame:
    """The ``index``-th depth image of the recording at ``path`` with its colour and camera info;
    ``depth_unit`` overrides the encoding's unit; T_world_cam (4, 4) (None: world = camera)."""
    reader_class = _any_reader()
    path = Path(path)
    if not path.exists():
        raise MissingFileError(f"{path}: no such bag (a ROS 2 bag folder, a .mcap or a ROS 1 .bag file)")
    try:
        with reader_class([path], default_typestore=_typestore()) as reader:
            chosen = _chosen_topics(reader.connections, topics, path)
            return _frame_from(reader, chosen, index, depth_unit, T_world_cam, path)
    except FrameError:
        raise
    except Exception as error:  # rosbags' own errors (AnyReaderError, ReaderError...) share no base class
        raise FrameError(f"{path}: not a readable bag ({type(error).__name__}: {error})") from None


def _any_reader():
    try:
        from rosbags.highlevel import AnyReader
    except ImportError:
        raise UsageError("reading bags needs the rosbags library: pip install 'binpick[ros]'") from None
    return AnyReader


def _typestore():
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_HUMBLE)  # for ROS 2 bags without message definitions; ROS 1 bags carry theirs


def _chosen_topics(connections, topics: BagTopics, path: Path) -> BagTopics:
    by_type: dict[str, list[str]] = {}
    for connection in connections:
        by_type.setdefault(connection.msgtype, []).append(connection.topic)
    images = sorted({t for kind in _IMAGE for t in by_type.get(kind, [])})
    compressed = sorted({t for kind in _COMPRESSED for t in by_type.get(kind, [])})
    infos = sorted({t for kind in _INFO for t in by_type.get(kind, [])})
    depth = topics.depth or _only([t for t in images if "depth" in t] or images, "depth image", path, "--depth-topic")
    for name, wanted, present in (("depth", depth, images), ("colour", topics.color, images + compressed)):
        if wanted is not None and wanted not in present:
            raise FrameError(f"{path}: no {name} image topic {wanted!r}; image topics: {images + compressed}")
    namespace = depth.rpartition("/")[0]
    color = topics.color or _beside(namespace, [t for t in images + compressed if t != depth and "depth" not in t])
    info = topics.camera_info or _beside(namespace, infos) or (infos[0] if len(infos) == 1 else None)
    if info is None or info not in infos:
        raise FrameError(f"{path}: no camera info for {depth!r} (CameraInfo topics: {infos}); name one: --info-topic")
    return BagTopics(depth, color, info)


def _only(candidates: list[str], what: str, path: Path, option: str) -> str:
    if len(candidates) != 1:
        raise FrameError(f"{path}: {len(candidates)} {what} topics {candidates}; name one: {option}")
    return candidates[0]


def _shared_parts(namespace: str, topic: str) -> int:
    """How many leading path parts ``topic`` shares with ``namespace`` (``/cam/depth``, ``/cam/color``: 1)."""
    a, b = namespace.strip("/").split("/"), topic.strip("/").split("/")
    return next((i for i, (x, y) in enumerate(zip(a, b)) if x != y), min(len(a), len(b)))


def _beside(namespace: str, candidates: list[str]) -> str | None:
    """The candidate sharing the most leading path parts with ``namespace``; the only candidate
    when none shares any; None when there are several and none shares any."""
    ranked = sorted(candidates, key=lambda topic: (-_shared_parts(namespace, topic), topic))
    if ranked and (_shared_parts(namespace, ranked[0]) > 0 or len(ranked) == 1):
        return ranked[0]
    return None


def _messages(reader, topic: str | None) -> list[tuple[float, object]]:
    """(header stamp [s], message) of every message on ``topic``, in recorded order."""
    if topic is None:
        return []
    connections = [c for c in reader.connections if c.topic == topic]
    found = []
    for connection, _, raw in reader.messages(connections=connections):
        message = reader.deserialize(raw, connection.msgtype)
        found.append((message.header.stamp.sec + 1e-9 * message.header.stamp.nanosec, message))
    return found


def _frame_from(reader, topics: BagTopics, index: int, depth_unit, T_world_cam, path: Path) -> BagFrame:
    depths = _messages(reader, topics.depth)
    if not 0 <= index < len(depths):
        raise FrameError(f"{path}: {topics.depth} holds {len(depths)} images; --bag-index {index} is not among them")
    stamp, depth_message = depths[index]
    encoding = depth_message.encoding
    if encoding not in DEPTH_ENCODINGS:
        raise FrameError(
            f"{path}: {topics.depth} has encoding {encoding!r}; depth needs one of {list(DEPTH_ENCODINGS)}"
        )
    raw = _pixels(depth_message, path)
    info = _nearest(_messages(reader, topics.camera_info), stamp)
    colors = _messages(reader, topics.color)
    color = _color(_nearest(colors, stamp), path) if colors else None
    frame = assemble_frame(
        raw, _intrinsics(info), depth_unit or DEPTH_ENCODINGS[encoding], T_world_cam, color,
        f"{path}:{topics.depth}", f"{path}:{topics.color}",
    )  # fmt: skip
    return BagFrame(frame, topics, stamp, encoding)


def _nearest(stamped: list[tuple[float, object]], stamp: float):
    return min(stamped, key=lambda item: abs(item[0] - stamp))[1]


def _pixels(message, path: Path) -> np.ndarray:
    """(H, W) or (H, W, C) array of an uncompressed Image, rows cut to their width (``step`` may pad)."""
    dtypes = {"16UC1": "u2", "mono16": "u2", "32FC1": "f4"}
    channels, _ = _COLOR_ENCODINGS.get(message.encoding, (1, None))
    dtype = np.dtype(dtypes.get(message.encoding, "u1")).newbyteorder(">" if message.is_bigendian else "<")
    data = np.asarray(message.data, dtype=np.uint8)
    row_bytes = message.width * channels * dtype.itemsize
    if message.step < row_bytes or data.size < message.step * message.height:
        raise FrameError(f"{path}: an image of {message.width}x{message.height} holds only {data.size} bytes")
    rows = data[: message.step * message.height].reshape(message.height, message.step)[:, :row_bytes]
    pixels = np.ascontiguousarray(rows).view(dtype).astype(dtype.newbyteorder("="))
    return pixels.reshape(message.height, message.width, channels) if channels > 1 else pixels


def _color(message, path: Path) -> np.ndarray:
    """(H, W, 3) uint8 RGB of an Image or CompressedImage."""
    if not hasattr(message, "encoding"):  # CompressedImage: JPEG or PNG bytes
        return decode_color(np.asarray(message.data, dtype=np.uint8).tobytes(), f"{path}: compressed colour")
    if message.encoding == "mono8":
        return np.repeat(_pixels(message, path)[..., None], 3, axis=2)
    if message.encoding not in _COLOR_ENCODINGS:
        raise FrameError(f"{path}: colour encoding {message.encoding!r}; use one of {['mono8', *_COLOR_ENCODINGS]}")
    return np.ascontiguousarray(_pixels(message, path)[..., _COLOR_ENCODINGS[message.encoding][1]])


def _intrinsics(info) -> Intrinsics:
    k = getattr(info, "k", None)
    k = getattr(info, "K", None) if k is None else k  # ROS 1 spells it K
    return Intrinsics.from_matrix(np.asarray(k, dtype=float).reshape(3, 3), int(info.width), int(info.height))
