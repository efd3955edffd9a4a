"""A 3D view of a plan in rerun (extra ``view``): the point cloud, the bin, the gripper at every
returned grasp with its rank and reward, and the reward heatmap.

``binpick plan --view`` opens the rerun viewer; ``--view plan.rrd`` saves the recording instead
(open it later with ``rerun plan.rrd``).  Entities (world frame, metres)::

    world/points        the frame's measured points, coloured (every ``stride``-th pixel)
    world/bin           the bin's inner floor and rim outline
    world/grasps/N      grasp N's fingers and palm (boxes), labelled "#N reward"; green = best
    world/camera        the camera's pose
    heatmap             the best reward of a grasp centred on each cell (image, as in --draw)
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import UsageError
from ..frame import RGBDFrame
from ..geometry import quaternion_from_matrix, transform_points
from .draw import colorize, reward_heatmap

__all__ = ["record_plan"]


def _rerun():
    try:
        import rerun
    except ImportError:
        raise UsageError("--view needs rerun: pip install 'binpick[view]'") from None
    return rerun


def _points(frame: RGBDFrame, stride: int) -> tuple[np.ndarray, np.ndarray | None]:
    """World points (N, 3) [m] of every ``stride``-th measured pixel and their colours (N, 3) uint8."""
    rays = frame.camera.intrinsics.rays()[::stride, ::stride]
    depth = frame.depth[::stride, ::stride]
    known = np.isfinite(depth) & (depth > 0)
    points = transform_points(frame.camera.T_world_cam, rays[known] * depth[known][:, None])
    colors = frame.color[::stride, ::stride][known] if frame.color is not None else None
    return points, colors


def _bin_outline(bin) -> list[np.ndarray]:
    """Line strips (5, 3) [m, world] of the inner floor and, with walls, the inner rim."""
    hx, hy = bin.half_extents
    square = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy], [-hx, -hy]])
    levels = (0.0, bin.wall_height) if bin.wall_height > 0 else (0.0,)
    return [transform_points(bin.T_world_bin, np.column_stack([square, np.full(5, z)])) for z in levels]


def _gripper_boxes(gripper, width: float, T_world_grasp: np.ndarray):
    """(centres (3, 3), half sizes (3, 3), quaternions xyzw (3, 4)) of the two fingers and the palm."""
    t, w, d_l = gripper.finger_thickness, gripper.finger_width, gripper.finger_length
    side = 0.5 * width + 0.5 * t
    local = np.array([[-side, 0.0, 0.5 * d_l], [side, 0.0, 0.5 * d_l], [0.0, 0.0, d_l + 0.5 * gripper.palm_height]])
    half = np.array(
        [[0.5 * t, 0.5 * w, 0.5 * d_l]] * 2
        + [[gripper.palm_half_length, gripper.palm_half_depth, 0.5 * gripper.palm_height]]
    )
    w_, x, y, z = quaternion_from_matrix(T_world_grasp[:3, :3])
    return transform_points(T_world_grasp, local), half, np.tile([x, y, z, w_], (3, 1))


def record_plan(result, frame: RGBDFrame, planner, path: str | Path | None = None, stride: int = 2) -> Path | None:
    """Log ``result`` (a :class:`~binpick.planner.PlanResult` of ``planner`` on ``frame``) to rerun:
    into the file ``path`` (returned), or, with None, to a viewer it starts."""
    rr = _rerun()
    recording = rr.RecordingStream("binpick-plan")
    if path is None:
        try:
            recording.spawn()
        except Exception as error:  # no display, no viewer binary: say so in one line
            raise UsageError(f"cannot open the rerun viewer ({error}); save a recording with --view plan.rrd") from None
    else:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        recording.save(str(path))
    points, colors = _points(frame, stride)
    recording.log("world/points", rr.Points3D(points, colors=colors, radii=0.001))
    recording.log("world/bin", rr.LineStrips3D(_bin_outline(planner.bin), colors=[[80, 120, 220]], radii=0.002))
    T = frame.camera.T_world_cam
    recording.log("world/camera", rr.Transform3D(translation=T[:3, 3], mat3x3=T[:3, :3]))
    for grasp in result.grasps:
        centres, half, quaternions = _gripper_boxes(planner.gripper, grasp.width, grasp.T_world_grasp)
        color = [40, 200, 80] if grasp.rank == 0 else [230, 160, 40]
        label = f"#{grasp.rank} {grasp.reward:.2f}"
        recording.log(
            f"world/grasps/{grasp.rank}",
            rr.Boxes3D(
                centers=centres, half_sizes=half, quaternions=quaternions, colors=[color] * 3, labels=[label] * 3
            ),
        )
    recording.log("heatmap", rr.Image(colorize(reward_heatmap(result), (0.0, 1.0))))
    recording.flush()
    return path
