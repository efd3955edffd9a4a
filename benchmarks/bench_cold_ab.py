"""Two source trees' cold ``binpick plan`` side by side: each plan in a new process, the trees in turn.

Run:  git worktree add --detach /tmp/before COMMIT
      python benchmarks/bench_cold_ab.py --before /tmp/before/src --after src [--runs 9]

Writes the small synthetic frame of :data:`binpick.eval.timing.FRAMES`, fills each tree's numba
cache with one plan, then runs ``--runs`` plans per tree alternately (``PYTHONPATH`` = the tree) and
prints each tree's median and range of wall time and whether both chose the same best grasp.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from bench_cold_start import _plan_arguments  # noqa: E402
from bench_serve import write_frame  # noqa: E402


def _cold_plan(source: str, arguments: list[str]) -> tuple[float, dict]:
    started = time.perf_counter()
    env = {**os.environ, "PYTHONPATH": str(Path(source).resolve())}
    done = subprocess.run([sys.executable, *arguments], capture_output=True, text=True, env=env)
    if done.returncode != 0:
        raise SystemExit(done.stderr)
    return time.perf_counter() - started, json.loads(done.stdout)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--before", required=True, help="the src/ folder of the first tree")
    parser.add_argument("--after", required=True, help="the src/ folder of the second tree")
    parser.add_argument("--runs", type=int, default=9)
    args = parser.parse_args()
    trees = {"before": args.before, "after": args.after}
    with tempfile.TemporaryDirectory() as folder:
        write_frame(Path(folder), "small")
        arguments = _plan_arguments(Path(folder))
        for source in trees.values():
            _cold_plan(source, arguments)  # fills this tree's numba cache
        times, best = {name: [] for name in trees}, {}
        for _ in range(args.runs):
            for name, source in trees.items():
                seconds, payload = _cold_plan(source, arguments)
                times[name].append(seconds)
                best[name] = payload["grasps"][0]["T_world_grasp"] if payload["grasps"] else None
    for name, values in times.items():
        print(f"{name}: median {statistics.median(values):.3f} s, range {min(values):.3f}-{max(values):.3f} s")
    print("same best grasp:", best["before"] == best["after"])


if __name__ == "__main__":
    main()
