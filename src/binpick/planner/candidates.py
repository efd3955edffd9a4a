"""Candidates of one plan: where they may be centred, their order, what has been accepted, their poses."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..frame import RGBDFrame
from ..geometry import Pose, invert_transform
from ..gripper import Gripper
from ..ortho import OrthoSpec
from ..window import crop_window
from .card import RewardChannels
from .result import PlannedGrasp

__all__ = ["raised_cells", "refined", "Candidates", "Ranking", "GraspFrames"]


def raised_cells(height_above_floor: np.ndarray, threshold: float) -> np.ndarray:
    """Where an orthographic image shows something raised: (H, W) bool.

    ``height_above_floor``: (H, W) float height [m] above the bin floor, NaN where unknown.  A cell
    is raised when it is known, at least ``threshold`` [m] high, and at least two of its four
    edge neighbours are too (cells outside the image count as not raised).  Isolated cells and
    isolated pairs, which is what depth noise makes, are dropped; every cell of a blob at least
    two cells wide, and of a one-cell-wide line, is kept.
    """
    with np.errstate(invalid="ignore"):  # NaN (unknown) compares False: not raised
        high = height_above_floor >= threshold
    padded = np.pad(high, 1).astype(np.int8)
    neighbours = padded[:-2, 1:-1] + padded[2:, 1:-1] + padded[1:-1, :-2] + padded[1:-1, 2:]
    return high & (neighbours >= 2)


def refined(
    model,
    spec: OrthoSpec,
    grid,
    channels: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    a: np.ndarray,
    m: np.ndarray,
    estimate: np.ndarray,
    count: int,
    model_channels: np.ndarray,
):
    """The first ``count`` candidates of a plan by ``model`` (on ``grid``) moved to the best of 27
    poses around their output cell.

    ``channels``: (H, W, C) float32 network input laid out by ``spec``; ``x``, ``y`` [m],
    ``a`` [rad] (plane frame), ``m`` (primitive) and ``estimate`` (reward) of the candidates
    in selection order, shape (n,).  The network has only rated the poses of its output grid
    (every ``stride`` pixels, every angle step); between them a grasp may be better centred.
    Each of the first ``count`` is re-rated on windows shifted by half a stride along the jaw
    axis and across it and turned by half an angle step (3 x 3 x 3 poses, its own primitive),
    and takes the best (``model_channels``: the model's output channel of each reward channel).
    Returns new (x, y, a, estimate), shape (n,), in the same order.
    """
    count = min(count, len(x))
    half_step = 0.5 * grid.stride / grid.pixels_per_metre  # [m]
    angles = grid.angles
    half_turn = 0.5 * (angles[1] - angles[0]) if len(angles) > 1 else 0.0  # [rad]
    along, across, turn = np.stack(np.meshgrid(*[(-1.0, 0.0, 1.0)] * 3, indexing="ij")).reshape(3, -1) * np.array(
        [[half_step], [half_step], [half_turn]]
    )  # (27,) each, grasp frame
    ca, sa = np.cos(a[:count, None]), np.sin(a[:count, None])
    poses = np.stack(
        [
            x[:count, None] + ca * along - sa * across,
            y[:count, None] + sa * along + ca * across,
            a[:count, None] + turn,
        ],
        axis=-1,
    )  # (count, 27, 3)
    windows = np.stack(
        [
            crop_window(channels, spec, px, py, pa, model.card.window_size, fill=0.0)
            for px, py, pa in poses.reshape(-1, 3)
        ]
    )
    rated = model.rewards(np.ascontiguousarray(np.moveaxis(windows, -1, 1)))[:, model_channels, 0, 0]
    rated = rated.reshape(count, along.size, -1)[np.arange(count), :, m[:count]]  # (count, 27), own channel
    best = rated.argmax(axis=1)
    x, y, a, estimate = x.copy(), y.copy(), a.copy(), estimate.astype(np.float64)
    x[:count], y[:count], a[:count] = poses[np.arange(count), best].T
    estimate[:count] = rated[np.arange(count), best]
    return x, y, a, estimate


@dataclass
class Ranking:
    """What a plan has accepted and set aside so far."""

    grasps: list = dataclasses.field(default_factory=list)
    order: list = dataclasses.field(default_factory=list)
    """Each accepted grasp's position in the selection order (the returned list keeps that order)."""
    kept_xy: list = dataclasses.field(default_factory=list)
    """Plane positions (x, y) [m] of the accepted grasps."""
    too_shallow: list = dataclasses.field(default_factory=list)
    """Indices of the candidates rejected as too shallow, in the order they were tried."""


@dataclass(frozen=True)
class Candidates:
    """Candidates in selection order, (n,) arrays each: output index (rotation k, reward channel m
    of :class:`RewardChannels`, row i, column j), planar pose (x, y [m], a [rad]) in the plane
    frame, and the estimated reward."""

    k: np.ndarray
    m: np.ndarray
    i: np.ndarray
    j: np.ndarray
    x: np.ndarray
    y: np.ndarray
    a: np.ndarray
    estimate: np.ndarray

    def __len__(self) -> int:
        return len(self.k)

    def reordered(self, order: np.ndarray) -> Candidates:
        """The same candidates in the order of the index array ``order`` (n,)."""
        return Candidates(*(getattr(self, f.name)[order] for f in dataclasses.fields(self)))


class GraspFrames:
    """Turns an adapted candidate into a :class:`PlannedGrasp` with its poses in the plane, world and camera frames."""

    def __init__(self, spec: OrthoSpec, frame: RGBDFrame, gripper: Gripper, channels: RewardChannels):
        self.T_world_plane = spec.T_world_plane
        self.T_cam_plane = invert_transform(frame.camera.T_world_cam) @ spec.T_world_plane
        self.gripper = gripper
        self.channels = channels

    def __call__(self, rank: int, c: Candidates, n: int, result, relaxed: str | None = None) -> PlannedGrasp:
        pose_plane = Pose(float(c.x[n]), float(c.y[n]), result.z, float(c.a[n]), result.b, result.c)
        T_plane = pose_plane.to_matrix()
        T_world = self.T_world_plane @ T_plane
        T_cam = self.T_cam_plane @ T_plane
        channel = int(c.m[n])
        primitive = int(self.channels.primitive[channel])
        return PlannedGrasp(
            rank,
            float(c.estimate[n]),
            primitive,
            self.gripper.width(primitive),
            pose_plane,
            Pose.from_matrix(T_world),
            Pose.from_matrix(T_cam),
            T_world,
            T_cam,
            (int(c.k[n]), primitive, int(c.i[n]), int(c.j[n])),
            relaxed,
            bool(result.collision_free),
            self.channels.variant_name(channel),
        )
