"""Randomized cells: one simulated cell per training episode, drawn from :class:`~binpick.cell.ranges.CellRanges`.

A model trained in one cell learns that cell's bin, camera and gripper along with the task
(issue 19: 0.77 of its grasps held in another cell, 0.92 at home).  :func:`draw_cell` draws a
:class:`~binpick.sim.scene.SimConfig` per episode from a seed: the bin, the camera (a sensor of
:data:`~binpick.cell.ranges.SENSORS`, moved back until it sees the whole bin), the depth noise
(distance-dependent, edge dropout and flying pixels, clustered holes), the gripper and the
physics.  With ``home_fraction`` of the episodes the default cell is kept unchanged, so that the
paper's cell stays inside what the model saw.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from ..camera import Camera
from ..cell.ranges import CellRanges, sensor_intrinsics
from ..gripper import Gripper
from ..workspace import Bin
from .scene import DepthNoise, SimConfig, camera_pose

__all__ = ["draw_cell"]


def draw_cell(ranges: CellRanges, rng: np.random.Generator, home: SimConfig | None = None) -> SimConfig:
    """One cell drawn from ``ranges`` (see the module docstring); the same generator state gives the
    same cell.  ``home``: the default cell, and what is not randomized (timestep, speeds, the
    objects' drop); None: :class:`~binpick.sim.scene.SimConfig`'s defaults."""
    home = home or SimConfig()
    if rng.random() < ranges.home_fraction:
        return home
    u = rng.uniform
    table = rng.random() < ranges.table_fraction
    bin = Bin(
        (float(u(*ranges.bin_side)), float(u(*ranges.bin_side))),
        0.0 if table else float(u(*ranges.wall_height)),
        float(u(*ranges.wall_thickness)),
    )
    config = replace(
        home,
        bin=bin,
        filing_offset=(0.0, bin.inner_size[1] + 2 * bin.wall_thickness + 0.1),
        gripper=_gripper(ranges, rng),
        intrinsics=sensor_intrinsics(str(rng.choice(ranges.sensors)), float(u(*ranges.focal_scale))),
        camera_distance=float(u(*ranges.camera_distance)),
        camera_tilt=float(u(*ranges.camera_tilt)),
        camera_yaw=float(u(-math.pi, math.pi)),
        camera_target=(float(u(-1, 1) * ranges.camera_target), float(u(-1, 1) * ranges.camera_target)),
        noise=_noise(ranges, rng),
        grip_force=float(u(*ranges.grip_force)),
        object_friction_scale=float(u(*ranges.object_friction_scale)),
        object_density_scale=float(u(*ranges.object_density_scale)),
    )
    config = _seeing_the_bin(config, farthest=ranges.camera_distance_limit)
    return replace(  # drawn last, so that the draws above are those of the ranges without them
        config,
        finger_speed=float(u(*ranges.finger_speed)),
        contact_force_stop=float(u(*ranges.contact_force_stop)),
        object_size_scale=float(u(*ranges.object_size_scale)),
    )


def _gripper(ranges: CellRanges, rng: np.random.Generator) -> Gripper:
    u = rng.uniform
    stroke, thickness = float(u(*ranges.max_stroke)), float(u(*ranges.finger_thickness))
    return Gripper(
        finger_length=float(u(*ranges.finger_length)),
        palm_height=float(u(*ranges.palm_height)),
        palm_half_length=0.5 * stroke + thickness + float(u(*ranges.palm_overhang)),
        palm_half_depth=float(u(*ranges.palm_half_depth)),
        finger_width=float(u(*ranges.finger_width)),
        finger_thickness=thickness,
        max_stroke=stroke,
    )


def _noise(ranges: CellRanges, rng: np.random.Generator) -> DepthNoise:
    u = rng.uniform
    return DepthNoise(
        sigma_0=float(u(*ranges.sigma_0)),
        sigma_2=float(u(*ranges.sigma_2)),
        baseline=float(u(*ranges.stereo_baseline)),
        edge_dropout=float(u(*ranges.edge_dropout)),
        dropout=float(u(*ranges.dropout)),
        hole_fraction=float(ranges.hole_fraction[0] + (ranges.hole_fraction[1] - ranges.hole_fraction[0]) * u() ** 1.5),
        hole_size=float(u(*ranges.hole_size)),
        flying_pixels=float(u(*ranges.flying_pixels)),
    )


def _seeing_the_bin(config: SimConfig, border: float = 0.03, step: float = 1.05, farthest: float = 2.0) -> SimConfig:
    """``config`` with the camera moved back along its axis until the bin's rim and floor corners
    all lie ``border`` (a fraction of the image size) inside the image."""
    bin = config.placed_bin()
    hx, hy = bin.half_extents + bin.wall_thickness
    corners = np.array([[sx * hx, sy * hy, z] for sx in (-1, 1) for sy in (-1, 1) for z in (0.0, bin.wall_height)])
    corners_world = corners + bin.T_world_bin[:3, 3]
    intrinsics = config.intrinsics
    while config.camera_distance < farthest:
        pixels, depth = Camera(intrinsics, camera_pose(config)).project(corners_world)
        u, v = pixels.T
        inside_u = np.all((u >= border * intrinsics.width) & (u <= (1 - border) * intrinsics.width))
        inside_v = np.all((v >= border * intrinsics.height) & (v <= (1 - border) * intrinsics.height))
        if inside_u and inside_v and np.all(depth > 0):
            return config
        config = replace(config, camera_distance=config.camera_distance * step)
    return config
