"""What to check when a frame shows nothing of the bin: a wrong depth unit, pose or bin, said with numbers.

:func:`view_hint` looks at where the frame's measured points land relative to the bin volume (the
inner floor footprint, from 5 cm below the floor to 30 cm above the walls).  When hardly any land
inside, it names the likeliest mistake: depths a power of ten off the camera's distance to the bin
(a unit such as mm given for 0.1 mm), no camera pose (world = camera), or a bin or pose that puts
the points beside, above or below the bin.  The numbers it quotes are what a user can compare with
their own setup.
"""

from __future__ import annotations

import math

import numpy as np

from ..frame import RGBDFrame
from ..geometry import invert_transform, transform_points
from .bin import Bin

__all__ = ["view_hint", "IN_BIN_FRACTION"]

IN_BIN_FRACTION = 0.01
"""Below this share of the measured points inside the bin volume, a frame is said to miss the bin."""
_BELOW_FLOOR, _ABOVE_WALLS = 0.05, 0.30  # [m] the bin volume's extent around the floor and the walls
_UNIT_FACTORS = (10.0, 0.1, 1000.0, 0.001, 100.0, 0.01)
_TYPICAL_DISTANCE = (0.15, 3.0)  # [m] a bin-picking camera to its bin: depths or a pose beyond look wrong


def view_hint(frame: RGBDFrame, bin: Bin) -> str | None:
    """One line saying what to check, or None when enough measured points lie inside the bin volume."""
    if not np.isfinite(frame.depth).any():
        return "no pixel of the depth image has a measurement: check the depth file and its unit"
    points = transform_points(invert_transform(bin.T_world_bin), frame.camera.depth_to_points(frame.depth)[0])
    half_x, half_y = bin.half_extents
    over_floor = (np.abs(points[:, 0]) <= half_x) & (np.abs(points[:, 1]) <= half_y)
    inside = over_floor & (points[:, 2] > -_BELOW_FLOOR) & (points[:, 2] < bin.wall_height + _ABOVE_WALLS)
    if inside.mean() >= IN_BIN_FRACTION:
        return None
    return _unit_hint(frame, bin) or _pose_hint(frame, points, over_floor, bin)


def _unit_hint(frame: RGBDFrame, bin: Bin) -> str | None:
    """A hint when the median depth is a power of ten off the camera's distance to the bin floor:
    the depth unit where the depths look wrong, the pose or bin where the distance does."""
    camera_to_bin = float(np.linalg.norm(frame.camera.T_world_cam[:3, 3] - bin.T_world_bin[:3, 3]))
    median = float(np.nanmedian(frame.depth))
    if camera_to_bin < 0.05 or median <= 0:  # no pose: the camera sits at the bin, nothing to compare
        return None
    ratio = median / camera_to_bin
    factor = next((f for f in _UNIT_FACTORS if abs(math.log10(ratio) - math.log10(f)) < 0.2), None)
    if factor is None:
        return None
    if _typical(median) and not _typical(camera_to_bin):
        return (
            f"the camera pose and the bin put the camera {camera_to_bin:.3g} m from the bin, while the depths "
            f"(median {median:.3g} m) look like a camera over a bin: check the bin's T_world_bin and the camera "
            "pose (metres, not millimetres)"
        )
    either = ", or the camera pose or the bin's T_world_bin" if _typical(camera_to_bin) and _typical(median) else ""
    return (
        f"the measured depths (median {median:.3g} m) are about {factor:g} times the camera's distance to "
        f"the bin from the pose ({camera_to_bin:.3g} m): is the depth unit off by that factor "
        f"(0.1mm for mm, mm for m){either}?"
    )


def _typical(distance: float) -> bool:
    """Whether ``distance`` [m] is one a bin-picking camera has to its bin."""
    return _TYPICAL_DISTANCE[0] <= distance <= _TYPICAL_DISTANCE[1]


def _pose_hint(frame: RGBDFrame, points: np.ndarray, over_floor: np.ndarray, bin: Bin) -> str:
    """A hint about the camera pose or the bin, from where the points lie in the bin frame."""
    if np.allclose(frame.camera.T_world_cam, np.eye(4)):
        return (
            "no camera pose was given, so the world frame is the camera's and the bin sits at the camera: "
            "give the camera pose T_world_cam (--pose) in the bin's world frame"
        )
    low, high = np.percentile(points, [5, 95], axis=0)
    if over_floor.mean() < IN_BIN_FRACTION:
        return (
            f"no measured point lies over the bin's floor (the points span x {low[0]:.2f}..{high[0]:.2f} m and y "
            f"{low[1]:.2f}..{high[1]:.2f} m in the bin frame, the floor +-{bin.half_extents[0]:.2f} x "
            f"+-{bin.half_extents[1]:.2f} m): check the bin's T_world_bin and the camera pose"
        )
    height = float(np.median(points[over_floor, 2]))
    where = "above" if height > 0 else "below"
    return (
        f"the points over the bin's floor lie {abs(height):.2f} m {where} it (median): check the camera pose's "
        "height and orientation, and the bin's T_world_bin"
    )
