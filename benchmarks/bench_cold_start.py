"""Wall time of a whole ``binpick plan`` process: what a cell that calls the CLI per frame waits.

Run:  python benchmarks/bench_cold_start.py [--runs 7] [--frame small|large] [--json out.json]

Writes one synthetic frame of :data:`binpick.eval.timing.FRAMES` to files, runs ``binpick plan
--json`` on it once (the first call fills numba's cache) and then ``--runs`` more times; reports
the median and range of the later runs' wall time, and the plan's own ``timing_ms.overall``.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from bench_serve import write_frame  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=7)
    parser.add_argument("--frame", default="small", choices=["small", "large"])
    parser.add_argument("--json", help="also write the report to this file")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as scratch:
        folder = Path(scratch)
        write_frame(folder, args.frame)
        command = [
            sys.executable,
            "-m",
            "binpick",
            "plan",
            "--json",
            "--depth",
            str(folder / "depth.png"),
            "--depth-unit",
            "mm",
            "--intrinsics",
            str(folder / "intrinsics.json"),
            "--color",
            str(folder / "color.png"),
            "--pose",
            str(folder / "pose.json"),
            "--bin",
            str(folder / "bin.json"),
        ]
        walls, plans = [], []
        for run in range(args.runs + 1):
            started = time.perf_counter()
            result = subprocess.run(command, capture_output=True, text=True, check=True)
            if run:  # the first run compiles the kernels into numba's cache
                walls.append(time.perf_counter() - started)
                plans.append(json.loads(result.stdout)["timing_ms"]["overall"])
    report = {
        "frame": args.frame,
        "runs": args.runs,
        "wall_s_median": float(np.median(walls)),
        "wall_s_range": [min(walls), max(walls)],
        "plan_ms_median": float(np.median(plans)),
    }
    print(
        f"binpick plan ({args.frame} frame), second and later calls: {report['wall_s_median']:.2f} s median "
        f"({report['wall_s_range'][0]:.2f}-{report['wall_s_range'][1]:.2f} s), of which planning "
        f"{report['plan_ms_median']:.0f} ms"
    )
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=2) + "\n")


if __name__ == "__main__":
    main()
