"""The ranges of randomized cells: what a model was trained over, and what a cell is checked against.

:class:`CellRanges` spans what users' cells span: the bin (inner size, wall height and thickness, 0
for a table), the camera (a common sensor's resolution and field of view, distance, tilt, yaw,
where it looks), the depth noise, the gripper (fingers, palm, stroke) and the physics (grip force,
object friction and density).  The simulator draws one cell per training episode from them
(:func:`binpick.sim.randomize.draw_cell`); a model trained so records them in its card
(``provenance["cells"]``), where the planner reads them to say which of a user's gripper, bin and
camera lie outside (:mod:`binpick.cell.coverage`).  Plain data: no simulator here.

Every range is a (low, high) pair of a uniform draw, in SI units (lengths [m], angles [rad]).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..camera import Intrinsics
from ..errors import ConfigError

__all__ = ["CellRanges", "SENSORS", "sensor_intrinsics", "centred_intrinsics", "Span", "one_cell_ranges"]

SENSORS = {
    # name: (width, height, horizontal field of view [deg]) of the depth stream (public data sheets,
    # rounded); the principal point is centred and pixels square, as MuJoCo's OpenGL camera needs.
    "realsense-d435-848x480": (848, 480, 87.0),
    "realsense-d415-848x480": (848, 480, 65.0),
    "realsense-d435-640x480": (640, 480, 79.5),
    "azure-kinect-nfov-640x576": (640, 576, 75.0),
    "zivid-2-972x600": (972, 600, 57.6),
    "phoxi-m-1032x772": (1032, 772, 63.2),
}
"""Depth sensors a randomized cell's camera is drawn from."""


def centred_intrinsics(width: int, height: int, fov_deg: float, focal_scale: float = 1.0) -> Intrinsics:
    """Square-pixel intrinsics with a centred principal point and horizontal field of view ``fov_deg``
    [deg], the focal length scaled by ``focal_scale`` (what MuJoCo's OpenGL camera renders)."""
    focal = focal_scale * 0.5 * width / math.tan(math.radians(0.5 * fov_deg))
    return Intrinsics(width, height, focal, focal, (width - 1) / 2.0, (height - 1) / 2.0)


def sensor_intrinsics(name: str, focal_scale: float = 1.0) -> Intrinsics:
    """Intrinsics of a :data:`SENSORS` entry, its focal length scaled by ``focal_scale``."""
    return centred_intrinsics(*SENSORS[name], focal_scale)


Span = tuple[float, float]


@dataclass(frozen=True)
class CellRanges:
    """The ranges of a randomized cell (uniform draws between each pair; lengths [m], angles [rad])."""

    bin_side: Span = (0.18, 0.60)
    """Inner length and width of the bin, drawn independently."""
    table_fraction: float = 0.15
    """Share of episodes without walls (a region of a table)."""
    wall_height: Span = (0.03, 0.15)
    wall_thickness: Span = (0.005, 0.03)
    camera_distance: Span = (0.40, 1.20)
    """From the camera to the point it looks at; raised where needed to see the whole bin."""
    camera_distance_limit: float = 2.0
    """... but never beyond this [m]."""
    camera_tilt: Span = (0.0, 0.40)
    camera_target: float = 0.05
    """The camera looks at a point up to this far (x and y) from the bin's centre."""
    sensors: tuple[str, ...] = tuple(SENSORS)
    focal_scale: Span = (0.95, 1.05)
    sigma_0: Span = (0.0002, 0.002)
    sigma_2: Span = (0.0005, 0.004)
    stereo_baseline: Span = (0.02, 0.08)
    edge_dropout: Span = (0.2, 0.8)
    dropout: Span = (0.0, 0.02)
    hole_fraction: Span = (0.0, 0.35)
    """Drawn as high * u ** 1.5 (u uniform): most frames lose a little, some a third."""
    hole_size: Span = (8.0, 48.0)
    flying_pixels: Span = (0.0, 0.5)
    finger_length: Span = (0.04, 0.12)
    finger_width: Span = (0.01, 0.03)
    finger_thickness: Span = (0.005, 0.015)
    max_stroke: Span = (0.05, 0.11)
    palm_overhang: Span = (0.0, 0.03)
    """The palm reaches this far beyond the fully opened fingers along the jaws."""
    palm_half_depth: Span = (0.015, 0.045)
    palm_height: Span = (0.03, 0.08)
    grip_force: Span = (20.0, 45.0)
    object_friction_scale: Span = (0.6, 1.3)
    object_density_scale: Span = (0.5, 2.0)
    finger_speed: Span = (0.1, 0.1)
    """Free closing speed of each finger [m/s].  The three ranges below default to a single value
    (the home cell's): not randomized, as in the cells every shipped model was trained in."""
    contact_force_stop: Span = (4.0, 4.0)
    """Contact force [N] that stops the approach."""
    object_size_scale: Span = (1.0, 1.0)
    """Every object's size is scaled by this (a set of 6 cm objects reaches 12 cm at 2)."""
    home_fraction: float = 0.2
    """Share of episodes in the default cell, unchanged."""
    facing_camera_fraction: float = 0.0
    """Share of the tables seen by a tilted camera that are planned on the plane square to the
    camera's axis (:meth:`binpick.workspace.Bin.facing_camera`: the table a slope in the image, as
    the camera-tilt benchmark row plans it), not on the table's own plane."""

    def __post_init__(self) -> None:
        for name in ("table_fraction", "home_fraction", "facing_camera_fraction"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ConfigError(f"{name} must lie in [0, 1], got {getattr(self, name)}")
        unknown = [s for s in self.sensors if s not in SENSORS]
        if unknown or not self.sensors:
            raise ConfigError(f"sensors must be some of {', '.join(SENSORS)}; got {list(self.sensors)}")


def one_cell_ranges(
    gripper,
    bin,
    camera_distance: float | None = None,
    camera_tilt: float | None = None,
    pixel_size: float | None = None,
) -> dict:
    """The ranges of a model trained in one cell, for its card's ``provenance["cells"]``: each
    quantity's one value as a (value, value) span, and ``"one_cell": True``.

    ``gripper`` (:class:`~binpick.gripper.Gripper`) and ``bin`` (:class:`~binpick.workspace.Bin`)
    as trained with; the camera's distance to the bin's floor centre [m], its tilt against the
    floor's normal [rad] and its pixel size on the floor [m] where known (None: not recorded, so
    not checked).  The coverage check gives a one-value span a slack of its tolerance times the
    value (:func:`binpick.cell.coverage.outside_training`)."""
    fields = ("finger_length", "finger_width", "finger_thickness", "max_stroke", "palm_half_depth", "palm_height")
    ranges: dict = {"one_cell": True, **{name: _one(getattr(gripper, name)) for name in fields}}
    ranges["palm_overhang"] = _one(gripper.palm_half_length - 0.5 * gripper.max_stroke - gripper.finger_thickness)
    ranges["bin_side"] = [float(min(bin.inner_size)), float(max(bin.inner_size))]
    ranges["table_fraction"] = 0.0 if bin.wall_height > 0 else 1.0
    ranges["wall_height"], ranges["wall_thickness"] = _one(bin.wall_height), _one(bin.wall_thickness)
    for name, value in (("camera_distance", camera_distance), ("camera_tilt", camera_tilt), ("pixel_size", pixel_size)):
        if value is not None:
            ranges[name] = _one(value)
    return ranges


def _one(value: float) -> list[float]:
    return [float(value), float(value)]
