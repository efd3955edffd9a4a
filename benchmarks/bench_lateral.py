"""Benchmark: the lateral controller C_bc (z, b, c, collision intervals, checks) per candidate.

Run:  python benchmarks/bench_lateral.py [--repeats 300] [--json]

Candidates are planar grasps at random places and angles in the orthographic image of a synthetic
20-object bin (top-down D435-like camera), with the default gripper, the bin check on, for every
primitive.  Target (issue: adaptive primitive): at most 1 ms median per candidate on this machine;
the paper reports 6 ms of adaption overhead.  The controller with ``slope_statistic="median"`` (what
``sim-6dof-v8`` is trained and plans with) is timed on the same candidates, interleaved with the default.
``--full`` skips the ``too_shallow`` check, which rejects most random candidates before b and c
are computed, so that every candidate takes the whole path (slopes, both collision intervals).
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from binpick.camera import Camera, D435_640x480, look_at
from binpick.gripper import Gripper
from binpick.lateral import LateralConfig, LateralController
from binpick.ortho import OrthoSpec, render_depth
from binpick.synthetic import SyntheticScene
from binpick.workspace import Bin


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=300)
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--full", action="store_true", help="skip the too_shallow check: time the whole path")
    args = parser.parse_args()

    bin = Bin()
    scene = SyntheticScene.random(np.random.default_rng(0), 20, bin)
    camera = Camera(D435_640x480, look_at((0.0, 0.0, 0.45), (0.0, 0.0, 0.0)))
    spec = OrthoSpec.for_bin(bin, 320.0)
    image = render_depth(scene.render(camera).depth, camera, spec)
    image = image.masked(spec.bin_interior(bin), fill_height=bin.wall_height)
    controller = LateralController(Gripper())
    rng = np.random.default_rng(1)
    half = bin.half_extents - 0.02
    candidates = [
        (
            float(rng.uniform(-half[0], half[0])),
            float(rng.uniform(-half[1], half[1])),
            float(rng.uniform(-np.pi / 2, np.pi / 2)),
            int(rng.integers(0, 4)),
        )
        for _ in range(args.repeats)
    ]
    median_slopes = LateralController(Gripper(), LateralConfig(slope_statistic="median", certainty=0.0))
    for each in (controller, median_slopes):
        each.adapt(image, 0.0, 0.0, 0.0, 0, bin=bin)  # warm-up
    samples, samples_median, outcomes = [], [], {}
    for x, y, a, m in candidates:
        started = time.perf_counter()
        result = controller.adapt(image, x, y, a, m, bin=bin, check_depth=not args.full)
        samples.append(1e3 * (time.perf_counter() - started))
        started = time.perf_counter()
        median_slopes.adapt(image, x, y, a, m, bin=bin, check_depth=not args.full)
        samples_median.append(1e3 * (time.perf_counter() - started))
        key = result.rejection.value if result.rejection else "accepted"
        outcomes[key] = outcomes.get(key, 0) + 1
    q1, median, q3 = np.percentile(samples, [25, 50, 75])
    report = {
        "median_ms": float(median),
        "iqr_ms": [float(q1), float(q3)],
        "candidates": len(samples),
        "median_slopes_median_ms": float(np.median(samples_median)),
        "outcomes": outcomes,
    }
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        print(
            f"lateral controller per candidate: median {median:.3f} ms, IQR {q1:.3f}-{q3:.3f} ms "
            f"over {len(samples)} candidates; outcomes {outcomes}"
        )
        print(
            f"with median slopes (certainty 0): median {report['median_slopes_median_ms']:.3f} ms "
            f"({report['median_slopes_median_ms'] / median:.2f}x)"
        )


if __name__ == "__main__":
    main()
