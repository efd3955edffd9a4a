"""``binpick demo``: the imaging pipeline on a synthetic bin, end to end, with pictures.

Until the simulator and the trained model land, the demo shows the part of the planner that exists:
an exact synthetic RGBD frame of a cluttered bin from a top-down D435-like camera, its
orthographic image on the bin floor, the 20 pre-rotated images the network consumes, and grasp
windows s' at a few places.  Everything it used is written beside the pictures as resolved JSON.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import config
from .camera import D435_640x480, Camera, look_at
from .draw import colorize, hstack_panels, ortho_panel, write_png
from .ortho import OrthoSpec, render_depth
from .synthetic import SyntheticScene
from .window import PlanarGrid, crop_window, default_angles, rotate_stack
from .workspace import Bin

__all__ = ["DemoConfig", "run_demo"]


@dataclass(frozen=True)
class DemoConfig:
    """Settings of ``binpick demo``."""

    seed: int = 0
    objects: int = 20
    camera_height: float = 0.45
    """Height of the top-down camera above the bin floor [m]."""
    pixels_per_metre: float = 320.0
    rotations: int = 20
    rotated_image_size: int = 110
    window_size: int = 32


def run_demo(out: Path, settings: DemoConfig = DemoConfig(), log=print) -> dict:
    """Run the demo, write pictures and JSON into ``out``, return the summary dictionary."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(settings.seed)
    bin = Bin()
    scene = SyntheticScene.random(rng, settings.objects, bin)
    camera = Camera(D435_640x480, look_at((0.0, 0.0, settings.camera_height), (0.0, 0.0, 0.0)))

    started = time.perf_counter()
    frame = scene.render(camera)
    log(f"[1/4] rendered a synthetic {camera.intrinsics.width}x{camera.intrinsics.height} RGBD frame "
        f"with {settings.objects} objects ({time.perf_counter() - started:.2f} s)")

    spec = OrthoSpec.for_bin(bin, settings.pixels_per_metre)
    render_depth(frame.depth, camera, spec, frame.color)  # compile / warm the kernel once
    started = time.perf_counter()
    ortho = render_depth(frame.depth, camera, spec, frame.color)
    render_ms = 1e3 * (time.perf_counter() - started)
    ortho = ortho.masked(spec.bin_interior(bin), fill_height=bin.wall_height, fill_color=(70, 90, 160))
    log(f"[2/4] orthographic image {spec.shape[1]}x{spec.shape[0]} px at {spec.pixels_per_metre:g} px/m "
        f"in {render_ms:.2f} ms, {100 * ortho.known_fraction:.1f} % cells known")

    grid = PlanarGrid(default_angles(settings.rotations), settings.rotated_image_size, settings.window_size,
                      spec.pixels_per_metre)
    started = time.perf_counter()
    stack = rotate_stack(np.nan_to_num(ortho.height, nan=0.0), spec, grid, fill=0.0)
    rotate_ms = 1e3 * (time.perf_counter() - started)
    log(f"[3/4] {len(grid.angles)} rotated images of {grid.image_size}x{grid.image_size} px in {rotate_ms:.2f} ms; "
        f"a stride-{grid.stride} network scores {np.prod(grid.shape)} planar grasps per primitive")

    rows, cols = spec.shape
    picks = [(float(x), float(y)) for x, y in zip(*spec.pixel_to_plane(rng.integers(10, rows - 10, 6), rng.integers(10, cols - 10, 6)))]
    windows = [crop_window(ortho.height, spec, x, y, a, settings.window_size)
               for (x, y), a in zip(picks, rng.uniform(-math.pi / 2, math.pi / 2, len(picks)))]

    height_range = (0.0, bin.wall_height)
    files = {
        "rgb": write_png(out / "rgb.png", frame.color),
        "depth": write_png(out / "depth.png", colorize(-frame.depth)),
        "ortho": write_png(out / "ortho.png", ortho_panel(ortho), scale=3),
        "rotations": write_png(out / "rotations.png", hstack_panels([colorize(s, height_range) for s in stack[::4]]), scale=2),
        "windows": write_png(out / "windows.png", hstack_panels([colorize(w, height_range) for w in windows]), scale=6),
    }
    resolved = {"demo": config.to_dict(settings), "bin": config.to_dict(bin), "camera": config.to_dict(camera),
                "ortho": config.to_dict(spec), "grid": config.to_dict(grid)}
    (out / "config.json").write_text(json.dumps(resolved, indent=2) + "\n")
    summary = {
        "out": str(out),
        "files": {k: str(v) for k, v in files.items()},
        "ortho_render_ms": render_ms,
        "rotate_ms": rotate_ms,
        "known_fraction": ortho.known_fraction,
        "planar_grasps_per_primitive": int(np.prod(grid.shape)),
    }
    log(f"[4/4] pictures and resolved config written to {out}/")
    return summary
