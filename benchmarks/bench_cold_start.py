"""Wall time of a whole ``binpick plan`` process: what a cell that calls the CLI per frame waits.

Run:  python benchmarks/bench_cold_start.py [--runs 7] [--frame small|large|real] [--python PY ...] [--json out.json]

Writes one synthetic frame of :data:`binpick.eval.timing.FRAMES` to files (``real``: a RealSense
SR300 frame of a tote from ``../shared/realdata/arc`` with its hand-fitted bin,
``tests/data/arc_camera0_bin.json``), runs ``binpick plan --json`` on it once per interpreter (the
first call fills numba's cache) and then ``--runs`` more times, the interpreters in turn, each
beside a cold ``binpick info`` (the same process start and imports of the package, no planning);
reports per interpreter the median and range of the later runs' wall time, the plan's own
``timing_ms.overall`` and the median ratio of plan to info.  ``--python`` names the interpreters of other
installs (default: this one), e.g. a deployment venv with only ``binpick[onnx]``: with SciPy
installed (the ``sim`` extra) numba imports ``scipy.linalg`` when it starts typing, which the
deployment install does not pay.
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

from binpick.info import machine

sys.path.insert(0, str(Path(__file__).parent))
from bench_serve import write_frame  # noqa: E402


def _plan_arguments(folder: Path) -> list[str]:
    """``-m binpick plan --json`` with the frame files written into ``folder``."""
    files = [("--depth", "depth.png"), ("--intrinsics", "intrinsics.json"), ("--color", "color.png")]
    files += [("--pose", "pose.json"), ("--bin", "bin.json")]
    return ["-m", "binpick", "plan", "--json", "--depth-unit", "mm"] + [
        part for flag, name in files for part in (flag, str(folder / name))
    ]


REAL = Path(__file__).resolve().parents[1] / ".." / "shared" / "realdata" / "arc" / "parallel-jaw-grasping_"
REAL_BIN = Path(__file__).resolve().parents[1] / "tests" / "data" / "arc_camera0_bin.json"


def _real_arguments() -> list[str]:
    """``-m binpick plan --json`` on the real frame (input-0 of camera 0, depth in 0.1 mm)."""
    files = [("--depth", "input-0.depth.png"), ("--color", "input-0.color.png")]
    files += [("--intrinsics", "camera-0.intrinsics.txt"), ("--pose", "camera-0.pose.txt")]
    paths = [part for flag, name in files for part in (flag, f"{REAL}{name}")]
    return ["-m", "binpick", "plan", "--json", "--depth-unit", "0.1mm", "--bin", str(REAL_BIN), *paths]


def _wall(command: list[str]) -> tuple[float, str]:
    started = time.perf_counter()
    result = subprocess.run(command, capture_output=True, text=True, check=True)
    return time.perf_counter() - started, result.stdout


def _timed_runs(pythons: list[str], arguments: list[str], runs: int) -> tuple[dict, dict, dict]:
    """({python: wall times [s]}, {python: the plans' own overall [ms]}, {python: ``binpick info``'s
    wall times [s]}) of ``runs`` calls each, in turn, after one call each that fills numba's cache."""
    walls, plans, infos = ({python: [] for python in pythons} for _ in range(3))
    for run in range(runs + 1):
        for python in pythons:
            wall, out = _wall([python, *arguments])
            info, _ = _wall([python, "-m", "binpick", "info"])
            if run:
                walls[python].append(wall)
                plans[python].append(json.loads(out)["timing_ms"]["overall"])
                infos[python].append(info)
    return walls, plans, infos


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=7)
    parser.add_argument("--frame", default="small", choices=["small", "large", "real"])
    parser.add_argument("--python", nargs="+", default=[sys.executable], help="interpreters to time, in turn")
    parser.add_argument("--json", help="also write the report to this file")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as scratch:
        folder = Path(scratch)
        if args.frame == "real":
            arguments = _real_arguments()
        else:
            write_frame(folder, args.frame)
            arguments = _plan_arguments(folder)
        walls, plans, infos = _timed_runs(args.python, arguments, args.runs)
    report = {"frame": args.frame, "runs": args.runs, "machine": machine(), "interpreters": {}}
    for python in args.python:
        row = {
            "scipy_installed": _has_scipy(python),
            "wall_s_median": float(np.median(walls[python])),
            "wall_s_range": [min(walls[python]), max(walls[python])],
            "plan_ms_median": float(np.median(plans[python])),
            "info_s_median": float(np.median(infos[python])),
            "plan_over_info_median": float(np.median(np.divide(walls[python], infos[python]))),
        }
        report["interpreters"][python] = row
        print(
            f"{python} (scipy {'installed' if row['scipy_installed'] else 'absent'}): binpick plan ({args.frame}"
            f" frame), second and later calls: {row['wall_s_median']:.2f} s median ({row['wall_s_range'][0]:.2f}-"
            f"{row['wall_s_range'][1]:.2f} s), of which planning {row['plan_ms_median']:.0f} ms; binpick info "
            f"{row['info_s_median']:.2f} s (plan / info {row['plan_over_info_median']:.2f})"
        )
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=2) + "\n")


def _has_scipy(python: str) -> bool:
    probe = subprocess.run(
        [python, "-c", "import importlib.util as u; print(bool(u.find_spec('scipy')))"],
        capture_output=True,
        text=True,
        check=True,
    )
    return probe.stdout.strip() == "True"


if __name__ == "__main__":
    main()
