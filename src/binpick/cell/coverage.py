"""Whether a cell lies inside what a model was trained for: warnings, not refusals.

A model trained over randomized cells records their ranges in its card
(``provenance["cells"]``, the fields of :class:`binpick.cell.ranges.CellRanges`).  The planner
compares the gripper, the bin and the camera it plans with against them and says which lie outside
(by more than ``tolerance`` of the range's width), so that a user knows when the grasps are an
extrapolation.  Cards without ranges (models trained in one cell) are not checked.
"""

from __future__ import annotations

import math

import numpy as np

from ..gripper import Gripper
from ..workspace import Bin

__all__ = ["outside_training", "camera_outside_training"]

_GRIPPER_FIELDS = ("finger_length", "finger_width", "finger_thickness", "max_stroke", "palm_half_depth", "palm_height")


def _outside(name: str, value: float, span, tolerance: float, unit: str = "m") -> str | None:
    low, high = (float(v) for v in span)
    slack = tolerance * (high - low)
    if low - slack <= value <= high + slack:
        return None
    return f"{name} {value:.3g} {unit} outside the trained {low:.3g}-{high:.3g} {unit}"


def outside_training(ranges: dict | None, gripper: Gripper, bin: Bin, tolerance: float = 0.1) -> list[str]:
    """What of ``gripper`` and ``bin`` lies outside the card's ``ranges`` (one phrase each)."""
    if not ranges:
        return []
    found = [_outside(f"gripper {name}", getattr(gripper, name), ranges[name], tolerance) for name in _GRIPPER_FIELDS]
    found += [_outside("bin side", side, ranges["bin_side"], tolerance) for side in bin.inner_size]
    if bin.wall_height > 0 or not ranges.get("table_fraction"):
        found.append(_outside("wall height", bin.wall_height, ranges["wall_height"], tolerance))
    found.append(_outside("wall thickness", bin.wall_thickness, ranges["wall_thickness"], tolerance))
    return [phrase for phrase in found if phrase]


def camera_outside_training(
    ranges: dict | None, T_world_cam: np.ndarray, bin: Bin, tolerance: float = 0.1
) -> list[str]:
    """What of the camera's pose ``T_world_cam`` (4, 4) relative to ``bin`` lies outside ``ranges``:
    its distance to the bin's floor centre [m] and its tilt against the floor's normal [rad]."""
    if not ranges:
        return []
    offset = T_world_cam[:3, 3] - bin.T_world_bin[:3, 3]
    distance = float(np.linalg.norm(offset))
    tilt = math.acos(float(np.clip(-T_world_cam[:3, 2] @ bin.T_world_bin[:3, 2], -1.0, 1.0)))
    nearest, farthest = ranges["camera_distance"][0], ranges.get("camera_distance_limit", ranges["camera_distance"][1])
    found = [
        _outside("camera distance", distance, (nearest, farthest), tolerance),
        _outside("camera tilt", tilt, ranges["camera_tilt"], tolerance, "rad"),
    ]
    return [phrase for phrase in found if phrase]
