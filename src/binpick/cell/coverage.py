"""Whether a cell lies inside what a model was trained for: warnings, not refusals.

A model trained over randomized cells records their ranges in its card
(``provenance["cells"]``, the fields of :class:`binpick.cell.ranges.CellRanges`); a model trained in
one cell records that cell (:func:`binpick.cell.ranges.one_cell_ranges`).  The planner compares the
gripper (fingers, stroke, palm), the bin and the camera (distance, tilt, pixel size on the floor) it
plans with against them and says which lie outside (by more than ``tolerance`` of the range's width,
or of the value for a one-value span), so that a user knows when the grasps are an extrapolation.
:func:`coverage_checks` names what a card lets be checked; a card without ranges allows nothing,
and the planner says so.
"""

from __future__ import annotations

import math

import numpy as np

from ..gripper import Gripper
from ..workspace import Bin

__all__ = ["outside_training", "camera_outside_training", "coverage_checks", "NO_RANGES"]

_GRIPPER_FIELDS = ("finger_length", "finger_width", "finger_thickness", "max_stroke", "palm_half_depth", "palm_height")

_ANGLE_SLACK = 0.035
"""[rad] The least slack of an angle's range (2 degrees): a one-cell model trained with a camera
straight above is not warned about a camera mounted a hair off."""

NO_RANGES = "the model's card records no training ranges: the gripper, bin and camera were not checked against them"
"""The warning of a plan whose model carries no ranges (a model from before 0.4, or the heuristic)."""


def _outside(name: str, value: float, span, tolerance: float, unit: str = "m") -> str | None:
    low, high = (float(v) for v in span)
    slack = tolerance * ((high - low) if high > low else abs(high))  # a one-value span: of the value
    slack = max(slack, _ANGLE_SLACK) if unit == "rad" else slack
    if low - slack <= value <= high + slack:
        return None
    return f"{name} {value:.3g} {unit} outside the trained {low:.3g}-{high:.3g} {unit}"


def palm_overhang(gripper: Gripper) -> float:
    """[m] How far the palm reaches beyond the fully opened fingers along the jaws (may be < 0)."""
    return gripper.palm_half_length - 0.5 * gripper.max_stroke - gripper.finger_thickness


def coverage_checks(ranges: dict | None) -> list[str]:
    """What the planner checks against ``ranges`` (a card's ``provenance["cells"]``): ``gripper``,
    ``palm overhang``, ``bin``, ``camera distance``, ``camera tilt``, ``pixel size``; [] for None."""
    if not ranges:
        return []
    found = ["gripper"] if all(name in ranges for name in _GRIPPER_FIELDS) else []
    found += ["palm overhang"] if "palm_overhang" in ranges else []
    found += ["bin"] if "bin_side" in ranges else []
    found += [name.replace("_", " ") for name in ("camera_distance", "camera_tilt") if name in ranges]
    found += ["pixel size"] if "pixel_size" in ranges or "sensors" in ranges else []
    return found


def outside_training(ranges: dict | None, gripper: Gripper, bin: Bin, tolerance: float = 0.1) -> list[str]:
    """What of ``gripper`` and ``bin`` lies outside the card's ``ranges`` (one phrase each)."""
    checks = coverage_checks(ranges)
    found = []
    if "gripper" in checks:
        found += [_outside(f"gripper {n}", getattr(gripper, n), ranges[n], tolerance) for n in _GRIPPER_FIELDS]
    if "palm overhang" in checks:
        found.append(_outside("gripper palm overhang", palm_overhang(gripper), ranges["palm_overhang"], tolerance))
    if "bin" in checks:
        found += [_outside("bin side", side, ranges["bin_side"], tolerance) for side in bin.inner_size]
        if bin.wall_height > 0 or not ranges.get("table_fraction"):
            found.append(_outside("wall height", bin.wall_height, ranges["wall_height"], tolerance))
        if bin.wall_height > 0:  # a table's walls have no thickness to compare
            found.append(_outside("wall thickness", bin.wall_thickness, ranges["wall_thickness"], tolerance))
    return [phrase for phrase in found if phrase]


def camera_outside_training(
    ranges: dict | None, T_world_cam: np.ndarray, bin: Bin, tolerance: float = 0.1, focal_length: float | None = None
) -> list[str]:
    """What of the camera relative to ``bin`` lies outside ``ranges``: its distance to the bin's
    floor centre [m] (pose ``T_world_cam`` (4, 4)), its tilt against the floor's normal [rad], and,
    given its ``focal_length`` [px], the size of a pixel on the floor there [mm]."""
    checks = coverage_checks(ranges)
    offset = T_world_cam[:3, 3] - bin.T_world_bin[:3, 3]
    distance = float(np.linalg.norm(offset))
    found = []
    if "camera distance" in checks:
        farthest = ranges.get("camera_distance_limit", ranges["camera_distance"][1])
        found.append(_outside("camera distance", distance, (ranges["camera_distance"][0], farthest), tolerance))
    if "camera tilt" in checks:
        tilt = math.acos(float(np.clip(-T_world_cam[:3, 2] @ bin.T_world_bin[:3, 2], -1.0, 1.0)))
        found.append(_outside("camera tilt", tilt, ranges["camera_tilt"], tolerance, "rad"))
    if "pixel size" in checks and focal_length:
        low, high = _trained_pixel_size(ranges)
        found.append(
            _outside("pixel size on the floor", 1e3 * distance / focal_length, (1e3 * low, 1e3 * high), tolerance, "mm")
        )
    return [phrase for phrase in found if phrase]


def _trained_pixel_size(ranges: dict) -> tuple[float, float]:
    """[m] The smallest and largest pixel on the floor of the ranges' sensors, focal scales and distances."""
    if "pixel_size" in ranges:
        return tuple(float(v) for v in ranges["pixel_size"])
    from .ranges import sensor_intrinsics

    focal = [sensor_intrinsics(name).fx for name in ranges["sensors"]]
    scale = ranges.get("focal_scale", (1.0, 1.0))
    farthest = ranges.get("camera_distance_limit", ranges["camera_distance"][1])
    return ranges["camera_distance"][0] / (max(focal) * scale[1]), farthest / (min(focal) * scale[0])
