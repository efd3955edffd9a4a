"""Benchmark: 640x480 RGBD frame -> orthographic image, and the 20-rotation batch.

Run:  python benchmarks/bench_ortho.py [--repeats 200] [--json]

Times, side by side in one process on the same synthetic frame (20 objects in the default bin,
top-down D435-like camera at 0.45 m):
- ``render_depth`` (the fused numba z-buffer straight from the depth image), with and without
  colour, at the issue's reference size (0.4 x 0.3 m at 400 px/m = 2.5 mm) and at the planner's
  default (bin + 2 cm margin at 320 px/m);
- ``render_points`` from a precomputed point cloud;
- the NumPy ``np.maximum.at`` z-buffer, the usual loop-free way, as the baseline for the ratio;
- ``rotate_stack``: 20 rotations of a 110 x 110 x 4 image.
Reports median and interquartile range in milliseconds; the first (compiling) call is excluded.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from binpick.camera import Camera, D435_640x480, look_at
from binpick.ortho import OrthoSpec, render_depth, render_points
from binpick.synthetic import SyntheticScene
from binpick.window import PlanarGrid, default_angles, rotate_stack
from binpick.workspace import Bin


def _time(function, repeats: int) -> dict:
    function()  # warm-up: numba compilation, caches
    samples = []
    for _ in range(repeats):
        started = time.perf_counter()
        function()
        samples.append(1e3 * (time.perf_counter() - started))
    q1, median, q3 = np.percentile(samples, [25, 50, 75])
    return {"median_ms": float(median), "iqr_ms": [float(q1), float(q3)], "repeats": repeats}


def _maximum_at_baseline(points: np.ndarray, spec: OrthoSpec) -> np.ndarray:
    """The NumPy z-buffer with np.maximum.at (height only): what numba is compared against."""
    rows, cols = spec.shape
    plane = spec.world_to_plane(points)
    col = np.floor(plane[:, 0] * spec.pixels_per_metre + cols / 2.0).astype(np.int64)
    row = np.floor(rows / 2.0 - plane[:, 1] * spec.pixels_per_metre).astype(np.int64)
    z = plane[:, 2]
    keep = (
        (z >= spec.height_range[0])
        & (z <= spec.height_range[1])
        & (col >= 0)
        & (col < cols)
        & (row >= 0)
        & (row < rows)
    )
    best = np.full(rows * cols, -np.inf)
    np.maximum.at(best, row[keep] * cols + col[keep], z[keep])
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=200)
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args()

    scene = SyntheticScene.random(np.random.default_rng(0), 20)
    camera = Camera(D435_640x480, look_at((0.0, 0.0, 0.45), (0.0, 0.0, 0.0)))
    frame = scene.render(camera)
    points, _ = camera.depth_to_points(frame.depth)
    reference = OrthoSpec((0.4, 0.3), 400.0)
    planner = OrthoSpec.for_bin(Bin(), 320.0)
    image = render_depth(frame.depth, camera, planner, frame.color)
    channels = np.dstack([np.nan_to_num(image.height), image.color.astype(np.float32) / 255.0]).astype(np.float32)
    grid = PlanarGrid(default_angles(20), 110, 32, planner.pixels_per_metre)

    results = {
        "frame": {"width": 640, "height": 480, "valid_pixels": int(np.isfinite(frame.depth).sum())},
        "render_depth_2.5mm": _time(lambda: render_depth(frame.depth, camera, reference), args.repeats),
        "render_depth_2.5mm_color": _time(
            lambda: render_depth(frame.depth, camera, reference, frame.color), args.repeats
        ),
        "render_points_2.5mm": _time(lambda: render_points(points, reference), args.repeats),
        "numpy_maximum_at_2.5mm": _time(lambda: _maximum_at_baseline(points, reference), max(20, args.repeats // 5)),
        "render_depth_planner_default_color": _time(
            lambda: render_depth(frame.depth, camera, planner, frame.color), args.repeats
        ),
        "rotate_stack_20x110x110x4": _time(lambda: rotate_stack(channels, planner, grid, fill=0.0), args.repeats),
    }
    results["speedup_vs_maximum_at"] = (
        results["numpy_maximum_at_2.5mm"]["median_ms"] / results["render_points_2.5mm"]["median_ms"]
    )
    if args.json:
        print(json.dumps(results, indent=2))
        return
    for name, value in results.items():
        if isinstance(value, dict) and "median_ms" in value:
            q1, q3 = value["iqr_ms"]
            print(f"{name:40s} median {value['median_ms']:7.3f} ms   IQR {q1:.3f}-{q3:.3f} ms")
    print(f"{'render_points vs np.maximum.at':40s} {results['speedup_vs_maximum_at']:.1f}x faster")


if __name__ == "__main__":
    main()
