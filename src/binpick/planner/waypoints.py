"""A planned grasp as a robot executes it: poses in the robot's base frame, waypoints, the gripper command.

Given where the world (the bin's frame, as ``binpick setup`` writes it) lies in the robot's base
frame, ``T_base_world`` (4, 4) (hand-eye calibration x the camera's pose in the world), each grasp
becomes the paper's primitive as four poses of the grasp frame (TCP between the fingertips, jaws
along x, palm towards +z; :mod:`binpick.geometry`), all in the base frame:

``pre_grasp``  ``standoff`` back along the approach (the grasp frame's +z) from the grasp: move here
               free, open the gripper to the command's opening;
``grasp``      the grasp pose: approach it linearly (stop on a contact force), close;
``lift``       ``lift`` straight up in the world (the bin's floor normal), orientation kept;
``retreat``    up to ``clearance`` above the bin's rim in the world, orientation kept: from here the
               arm may turn towards the place pose.

The gripper command: ``opening`` [m] (the primitive's pre-shape), ``speed`` [m/s] and ``force``
[N] of the close.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError
from ..geometry import as_transform, make_transform

__all__ = ["WaypointConfig", "robot_waypoints"]


@dataclass(frozen=True)
class WaypointConfig:
    """The motions around a grasp (lengths [m], speed [m/s], force [N])."""

    standoff: float = 0.10
    lift: float = 0.12
    clearance: float = 0.05
    speed: float = 0.1
    force: float = 30.0

    def __post_init__(self) -> None:
        for name in ("standoff", "lift", "clearance", "speed", "force"):
            if not getattr(self, name) >= 0:
                raise ConfigError(f"waypoints: {name} must be >= 0, got {getattr(self, name)}")


def robot_waypoints(grasp, T_base_world, bin, config: WaypointConfig = WaypointConfig()) -> dict:
    """The JSON-ready robot view of ``grasp`` (a :class:`~binpick.planner.PlannedGrasp`):
    ``T_base_grasp`` (4, 4), the waypoints (name, ``T_base`` (4, 4)) in order, the gripper command;
    ``T_base_world`` (4, 4) from the world to the robot's base, ``bin`` the planning bin (its rim
    height bounds the retreat)."""
    T_base_world = as_transform(T_base_world, "T_base_world")
    T_world_grasp = np.asarray(grasp.T_world_grasp, dtype=float)
    up = np.asarray(bin.T_world_bin, dtype=float)[:3, 2]  # the bin floor's normal in the world
    floor_at_grasp = float(up @ (T_world_grasp[:3, 3] - np.asarray(bin.T_world_bin, dtype=float)[:3, 3]))
    rise_to_rim = max(bin.wall_height + config.clearance - floor_at_grasp, config.lift)
    in_world = {
        "pre_grasp": T_world_grasp @ make_transform(np.eye(3), (0.0, 0.0, config.standoff)),
        "grasp": T_world_grasp,
        "lift": make_transform(np.eye(3), config.lift * up) @ T_world_grasp,
        "retreat": make_transform(np.eye(3), rise_to_rim * up) @ T_world_grasp,
    }
    return {
        "T_base_grasp": (T_base_world @ T_world_grasp).tolist(),
        "waypoints": [{"name": name, "T_base": (T_base_world @ pose).tolist()} for name, pose in in_world.items()],
        "gripper": {"opening": float(grasp.width), "speed": config.speed, "force": config.force},
    }
