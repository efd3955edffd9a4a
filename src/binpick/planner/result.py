"""What a plan returns: the accepted grasps with their poses in every frame, and the JSON of ``binpick plan``."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..geometry import Pose
from ..ortho import OrthoImage
from ..window import PlanarGrid

__all__ = ["PlannedGrasp", "PlanResult", "plan_report"]


@dataclass(frozen=True)
class PlannedGrasp:
    """One accepted grasp.

    ``pose_world`` / ``pose_camera``: (x, y, z, a, b, c) of the grasp frame (TCP between the
    fingertips, jaws along x, approach along -z) in the world and camera frames;
    ``T_world_grasp`` / ``T_cam_grasp`` the same as 4x4 matrices; ``pose_plane`` in the
    orthographic image's plane frame, where a, b, c are the paper's angles.
    """

    rank: int
    reward: float
    primitive: int
    width: float
    pose_plane: Pose
    pose_world: Pose
    pose_camera: Pose
    T_world_grasp: np.ndarray
    T_cam_grasp: np.ndarray
    index: tuple[int, int, int, int]
    """(rotation, primitive, row, column) of the network output."""
    relaxed: str | None = None
    """None: the grasp passed every check; ``"too_shallow"``: it did not (a fallback, see the module
    docstring)."""
    collision_free: bool = True
    """False in planar mode, where the collision model's verdict is reported, not enforced
    (``LateralConfig.reject_planar_collisions``): the upright gripper would touch something; and
    with ``LateralConfig.fingertip_floor_contact``, where a tilted fingertip meets the floor."""
    lateral_variant: str = "model"
    """The lateral choice b and c came from: ``model`` (the model-based controller), or the name of
    the learned-lateral model's variant (:data:`binpick.lateral.LEARNED_VARIANTS`)."""
    spread_fill_in: bool = False
    """True when the grasp lies nearer than ``PlannerConfig.spread`` to a better one: too few
    grasps were that far apart, so it fills the list (only ``nms_radius`` from the others)."""

    def to_dict(self) -> dict:
        return {
            "rank": self.rank,
            "reward": self.reward,
            "primitive": self.primitive,
            "width": self.width,
            "relaxed": self.relaxed,
            "collision_free": self.collision_free,
            "lateral_variant": self.lateral_variant,
            "spread_fill_in": self.spread_fill_in,
            "pose_plane": self.pose_plane.to_dict(),
            "pose_world": self.pose_world.to_dict(),
            "pose_camera": self.pose_camera.to_dict(),
            "T_world_grasp": self.T_world_grasp.tolist(),
            "T_cam_grasp": self.T_cam_grasp.tolist(),
            "index": list(self.index),
        }


@dataclass
class PlanResult:
    """Grasps (best first), why the other candidates were rejected, and where the time went [ms]."""

    grasps: list[PlannedGrasp]
    rejections: dict[str, int]
    timing_ms: dict[str, float]
    image: OrthoImage
    rewards: np.ndarray
    """(N, M, H', W') rewards of every planar grasp."""
    grid: PlanarGrid
    allowed: np.ndarray
    """(N, H', W') bool: output cells whose grasp centre lies over the bin floor."""
    warnings: list[str] = dataclasses.field(default_factory=list)
    """What was mended in the frame (:attr:`binpick.frame.RGBDFrame.warnings`), then what of the
    gripper, bin and camera lies outside the model's training ranges (its card's
    ``provenance["cells"]``, :mod:`binpick.cell.coverage`), or that the card has no ranges."""
    coverage_checked: list[str] = dataclasses.field(default_factory=list)
    """What was checked against the model's training ranges (``gripper``, ``palm overhang``, ``bin``,
    ``camera distance``, ``camera tilt``, ``pixel size``); empty when the card has no ranges."""

    def to_dict(self) -> dict:
        return {
            "grasps": [g.to_dict() for g in self.grasps],
            "rejections": self.rejections,
            "timing_ms": self.timing_ms,
            "warnings": self.warnings,
            "coverage_checked": self.coverage_checked,
        }


def plan_report(result: PlanResult, planner, model_name: str, T_base_world=None) -> dict:
    """The JSON object of ``binpick plan --json`` and of the service's ``POST /plan``: the result,
    the model's name, and the resolved settings it was planned with (gripper, bin, planner).  With
    ``T_base_world`` (4, 4), each grasp also carries ``robot``: its pose in the robot's base frame,
    waypoints and gripper command (:mod:`binpick.planner.waypoints`)."""
    from .. import config as config_io

    payload = result.to_dict()
    if T_base_world is not None:
        from .waypoints import robot_waypoints

        for grasp, row in zip(result.grasps, payload["grasps"]):
            row["robot"] = robot_waypoints(grasp, T_base_world, planner.bin)
    return {
        **payload,
        "model": str(model_name),
        "mode": planner.config.mode,
        "gripper": config_io.to_dict(planner.gripper),
        "bin": config_io.to_dict(planner.bin),
        "planner": config_io.to_dict(planner.config),
    }
