"""A plan as ROS 2 messages in a bag (MCAP storage) that RViz, Foxglove or ``ros2 bag play`` open,
written without a ROS install (the optional ``rosbags`` library, extra ``ros``).

Topics, stamped with the time of writing:

``/binpick/grasps``   ``geometry_msgs/msg/PoseArray``: the grasp frames, best first (TCP between
                      the fingertips, jaws along x, palm towards +z);
``/binpick/markers``  ``visualization_msgs/msg/MarkerArray``: one arrow per grasp along its approach,
                      from 10 cm back to the TCP, green for the best, fading with rank.

Poses are in ``frame_id``: ``world`` (the bin's frame) or, when the plan carries robot poses
(``--base-pose``), ``base``.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np

from ..errors import UsageError
from ..geometry import quaternion_from_matrix

__all__ = ["write_plan_bag"]


def write_plan_bag(path: str | os.PathLike, payload: dict) -> Path:
    """Write the plan JSON ``payload`` (``binpick plan --json``'s object) as a ROS 2 bag folder at ``path``."""
    try:
        from rosbags.rosbag2 import StoragePlugin, Writer
        from rosbags.typesys import Stores, get_typestore
    except ImportError:
        raise UsageError("writing a ROS 2 bag needs the rosbags library: pip install 'binpick[ros]'") from None
    path = Path(path)
    if path.exists():
        raise UsageError(f"{path} exists: a bag is a new folder; give another name or remove it")
    store = get_typestore(Stores.ROS2_HUMBLE)
    robot = bool(payload["grasps"]) and "robot" in payload["grasps"][0]
    frame_id = "base" if robot else "world"
    matrices = [np.array(g["robot"]["T_base_grasp"] if robot else g["T_world_grasp"]) for g in payload["grasps"]]
    now = time.time_ns()
    header = store.types["std_msgs/msg/Header"](
        stamp=store.types["builtin_interfaces/msg/Time"](sec=now // 10**9, nanosec=now % 10**9), frame_id=frame_id
    )
    messages = [
        ("/binpick/grasps", "geometry_msgs/msg/PoseArray", _pose_array(store, header, matrices)),
        ("/binpick/markers", "visualization_msgs/msg/MarkerArray", _arrows(store, header, matrices)),
    ]
    with Writer(path, version=8, storage_plugin=StoragePlugin.MCAP) as writer:
        for topic, msgtype, message in messages:
            connection = writer.add_connection(topic, msgtype, typestore=store)
            writer.write(connection, now, store.serialize_cdr(message, msgtype))
    return path


def _pose(store, T: np.ndarray):
    types = store.types
    w, x, y, z = quaternion_from_matrix(T[:3, :3])
    return types["geometry_msgs/msg/Pose"](
        position=types["geometry_msgs/msg/Point"](x=float(T[0, 3]), y=float(T[1, 3]), z=float(T[2, 3])),
        orientation=types["geometry_msgs/msg/Quaternion"](x=float(x), y=float(y), z=float(z), w=float(w)),
    )


def _pose_array(store, header, matrices: list[np.ndarray]):
    return store.types["geometry_msgs/msg/PoseArray"](header=header, poses=[_pose(store, T) for T in matrices])


def _arrows(store, header, matrices: list[np.ndarray]):
    types = store.types
    Marker, Point = types["visualization_msgs/msg/Marker"], types["geometry_msgs/msg/Point"]
    markers = []
    for rank, T in enumerate(matrices):
        start, tip = T[:3, 3] + 0.10 * T[:3, 2], T[:3, 3]
        shade = 1.0 / (1 + rank)
        markers.append(
            Marker(
                header=header, ns="binpick", id=rank, type=Marker.ARROW, action=0, pose=_pose(store, np.eye(4)),
                scale=types["geometry_msgs/msg/Vector3"](x=0.005, y=0.01, z=0.015),
                color=types["std_msgs/msg/ColorRGBA"](r=float(1 - shade), g=float(shade), b=0.2, a=1.0),
                lifetime=types["builtin_interfaces/msg/Duration"](sec=0, nanosec=0), frame_locked=False,
                points=[Point(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in (start, tip)], colors=[],
                texture_resource="", texture=types["sensor_msgs/msg/CompressedImage"](
                    header=header, format="", data=np.zeros(0, np.uint8)
                ),
                uv_coordinates=[], text="", mesh_resource="",
                mesh_file=types["visualization_msgs/msg/MeshFile"](filename="", data=np.zeros(0, np.uint8)),
                mesh_use_embedded_materials=False,
            )
        )  # fmt: skip
    return types["visualization_msgs/msg/MarkerArray"](markers=markers)
