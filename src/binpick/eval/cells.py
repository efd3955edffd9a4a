"""Held-out cells: bins, cameras, grippers and noise that no training run draws, for the benchmark.

A model trained over randomized cells (:mod:`binpick.cell.ranges`) is measured here on cells it
never saw: each differs from the default cell in every part, uses a sensor that is not in
:data:`binpick.cell.ranges.SENSORS`, and was fixed before any model was measured on it.  The
grippers are shaped like common ones (lengths rounded; not datasheet-exact).

=========  ================================================================================
tote       0.50 x 0.35 m tote, 12 cm walls; camera 0.95 m away, tilted 0.15 rad, 720 x 540
           px at 70 deg, 25 % clustered holes; long-stroke gripper (6 cm fingers, 8.5 cm)
tray       0.32 x 0.22 m tray, 7 cm walls; camera 0.6 m away, tilted 0.3 rad, 800 x 600 px at
           60 deg, 10 % holes; narrow gripper (5 cm fingers, 6 cm stroke, 1.5 cm wide)
table      a 0.45 x 0.40 m region of a table, no walls; camera 1.0 m away, tilted 0.25 rad,
           1024 x 768 px at 55 deg, 5 % holes; wide hand (5 cm fingers, 8 cm stroke, 2 cm wide)
=========  ================================================================================
"""

from __future__ import annotations

from dataclasses import replace

from ..cell.ranges import centred_intrinsics
from ..gripper import Gripper
from ..sim.scene import DepthNoise, SimConfig
from ..workspace import Bin

__all__ = ["HELD_OUT_CELLS", "held_out_cell"]


def _tote() -> SimConfig:
    return SimConfig(
        bin=Bin((0.50, 0.35), 0.12, 0.015),
        filing_offset=(0.0, 0.50),
        gripper=Gripper(
            finger_length=0.06,
            palm_height=0.07,
            palm_half_length=0.07,
            palm_half_depth=0.035,
            finger_width=0.022,
            finger_thickness=0.009,
            max_stroke=0.085,
        ),
        intrinsics=centred_intrinsics(720, 540, 70.0),
        camera_distance=0.95,
        camera_tilt=0.15,
        camera_yaw=0.6,
        camera_target=(0.02, -0.01),
        noise=DepthNoise(
            sigma_0=0.001, sigma_2=0.002, baseline=0.06, hole_fraction=0.25, hole_size=30.0, flying_pixels=0.3
        ),
        grip_force=35.0,
        object_friction_scale=0.8,
    )


def _tray() -> SimConfig:
    return SimConfig(
        bin=Bin((0.32, 0.22), 0.07, 0.008),
        filing_offset=(0.0, 0.35),
        gripper=Gripper(
            finger_length=0.05,
            palm_height=0.04,
            palm_half_length=0.045,
            palm_half_depth=0.02,
            finger_width=0.015,
            finger_thickness=0.008,
            max_stroke=0.06,
        ),
        intrinsics=centred_intrinsics(800, 600, 60.0),
        camera_distance=0.60,
        camera_tilt=0.30,
        camera_yaw=-2.0,
        noise=DepthNoise(
            sigma_0=0.0005, sigma_2=0.003, baseline=0.04, hole_fraction=0.10, hole_size=16.0, flying_pixels=0.2
        ),
        grip_force=25.0,
        object_density_scale=1.5,
    )


def _table() -> SimConfig:
    return SimConfig(
        bin=Bin((0.45, 0.40), 0.0, 0.01),
        filing_offset=(0.0, 0.60),
        gripper=Gripper(
            finger_length=0.05,
            palm_height=0.06,
            palm_half_length=0.06,
            palm_half_depth=0.03,
            finger_width=0.02,
            finger_thickness=0.01,
            max_stroke=0.08,
        ),
        intrinsics=centred_intrinsics(1024, 768, 55.0),
        camera_distance=1.0,
        camera_tilt=0.25,
        camera_yaw=2.5,
        noise=DepthNoise(sigma_0=0.0003, sigma_2=0.001, baseline=0.08, hole_fraction=0.05, hole_size=40.0),
        object_friction_scale=1.1,
    )


HELD_OUT_CELLS = {"tote": _tote, "tray": _tray, "table": _table}
"""Name -> a function building the cell (see the module docstring)."""


def held_out_cell(name: str, camera_backend: str = "auto") -> SimConfig:
    """The held-out cell ``name`` (see the module docstring)."""
    return replace(HELD_OUT_CELLS[name](), camera_backend=camera_backend)
