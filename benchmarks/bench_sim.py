"""Benchmark: simulated grasp attempts (observe + approach + close + lift + release + settle).

Run:  python benchmarks/bench_sim.py [--attempts 40] [--json]

Each attempt observes an RGBD frame (640x480, OpenGL, noise on) and executes a top-down grasp at a
random angle on a random object still in the pick bin (refilling when it is empty), so that the
physics of real contacts, not of empty air, is timed.  Reports the median wall time per attempt for
1, 20 and 30 objects in one process, and the throughput (attempts per hour) of 1 and 2 worker
processes on 20 objects.  Target (issue: MuJoCo world): at most 0.3 s median per attempt with 20
objects on one core.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import time

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402


def _attempts(objects: int, attempts: int, seed: int) -> list[float]:
    from binpick.cell import GraspCommand
    from binpick.geometry import Pose
    from binpick.sim.world import SimCell

    cell = SimCell(None, "train", count=objects, seed=seed)
    rng = np.random.default_rng(seed)
    floor = cell.config.T_world_bin[2, 3]
    durations = []
    for _ in range(attempts):
        if cell.remaining() == 0:
            cell.reset()
        started = time.perf_counter()
        cell.observe()
        inside = [i for i, flag in enumerate(cell.state.in_pick_bin) if flag]
        x, y, z = cell.object_position(inside[int(rng.integers(len(inside)))])
        command = GraspCommand.from_pose(Pose(x, y, max(z - 0.01, floor + 0.004), rng.uniform(-1.5, 1.5)), 0.055)
        cell.execute(command)
        durations.append(time.perf_counter() - started)
    return durations


def _worker(arguments) -> int:
    objects, attempts, seed = arguments
    _attempts(objects, attempts, seed)
    return attempts


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--attempts", type=int, default=40)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    report = {}
    for objects in (1, 20, 30):
        durations = _attempts(objects, args.attempts, seed=100 + objects)
        q1, median, q3 = np.percentile(durations, [25, 50, 75])
        report[f"{objects}_objects"] = {
            "median_s": float(median),
            "iqr_s": [float(q1), float(q3)],
            "attempts_per_hour_1_process": 3600.0 / float(np.mean(durations)),
        }
    for workers in (1, 2):
        started = time.perf_counter()
        with multiprocessing.get_context("spawn").Pool(workers) as pool:
            done = sum(pool.map(_worker, [(20, args.attempts, 200 + w) for w in range(workers)]))
        elapsed = time.perf_counter() - started
        report[f"throughput_20_objects_{workers}_workers"] = {
            "attempts": done,
            "seconds": elapsed,
            "attempts_per_hour": 3600.0 * done / elapsed,
        }
    if args.json:
        print(json.dumps(report, indent=2))
        return
    for objects in (1, 20, 30):
        r = report[f"{objects}_objects"]
        print(
            f"{objects:2d} objects: median {r['median_s']:.3f} s per attempt "
            f"(IQR {r['iqr_s'][0]:.3f}-{r['iqr_s'][1]:.3f}),"
            f" {r['attempts_per_hour_1_process']:.0f} attempts/h in one process"
        )
    for workers in (1, 2):
        r = report[f"throughput_20_objects_{workers}_workers"]
        print(
            f"20 objects, {workers} worker(s): {r['attempts_per_hour']:.0f} attempts/h "
            f"({r['attempts']} attempts in {r['seconds']:.1f} s, including start-up)"
        )


if __name__ == "__main__":
    main()
