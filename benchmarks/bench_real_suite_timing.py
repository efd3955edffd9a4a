"""Warm plans on every real frame of the real-frame suite that setup fitted, and the ARC frames.

Run:  python experiments/real_suite.py --gqcnn PATH --out runs/real-suite
      python benchmarks/bench_real_suite_timing.py --suite runs/real-suite [--rounds 3] [--threads 1]
          [--backend onnx] [--json out.json]

For each frame of ``SUITE/frames`` whose ``binpick setup`` wrote a fit (``SUITE/NAME/bin.json``),
and has a colour image (the shipped models need RGBD), and for the two ARC tote frames of
``../shared/realdata`` with their hand-fitted bins, runs
``binpick timing --json --synthetic`` (no synthetic frame: only that one) with the fitted pose and
bin, the frames in turn, ``--rounds`` times, and prints the shipped 6-DoF configuration's median
plan time (overall, inference) per frame (the median over rounds), the slowest, those over 50 ms and
the machine.  Fits that were judged wrong are timed too (a plan's time does not
depend on the fit being right).
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).parent))
from bench_warm_ab import _real_arguments, _shipped  # noqa: E402


def _suite_arguments(suite: Path) -> dict[str, list[str]]:
    """name -> the timing arguments of each suite frame setup fitted."""
    found = {}
    for folder in sorted((suite / "frames").iterdir()):
        fit = suite / folder.name
        if not (fit / "bin.json").is_file():
            continue
        files = {path.suffix: path for path in folder.iterdir()}
        depth = next(path for path in folder.iterdir() if path.name.startswith("depth"))
        arguments = ["--depth", str(depth), "--depth-unit", "m", "--intrinsics", str(files[".intr"])]
        color = [path for path in folder.iterdir() if path.name.startswith("color")]
        if not color:
            print(f"{folder.name:20s} not timed: no colour image (the shipped models need RGBD)")
            continue
        arguments += ["--color", str(color[0])]
        found[folder.name] = arguments + ["--pose", str(fit / "pose.json"), "--bin", str(fit / "bin.json")]
    return found


def _time(name: str, arguments: list[str], args) -> tuple[dict, tuple[float, float]]:
    """(machine, (overall, inference) [ms]) of one ``binpick timing`` run on a frame."""
    command = [sys.executable, "-m", "binpick", "timing", "--json", "--synthetic", "--backend", args.backend]
    command += (["--threads", str(args.threads)] if args.threads else []) + arguments
    done = subprocess.run(command, capture_output=True, text=True)
    if done.returncode != 0:
        raise SystemExit(f"{name}: {done.stderr.strip().splitlines()[-1]}")
    result = json.loads(done.stdout)
    return result["machine"], _shipped(result)["yours"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--suite", type=Path, required=True, help="the --out folder of experiments/real_suite.py")
    parser.add_argument("--threads", type=int)
    parser.add_argument("--backend", default="auto")
    parser.add_argument("--rounds", type=int, default=1, help="every frame this many times, the frames in turn")
    parser.add_argument("--json")
    args = parser.parse_args()
    frames = {**_suite_arguments(args.suite), "arc-camera-0": _real_arguments(0), "arc-camera-1": _real_arguments(1)}
    runs: dict[str, list] = {name: [] for name in frames}
    machine = None
    for round_ in range(args.rounds):
        for name, arguments in frames.items():
            machine, (overall, inference) = _time(name, arguments, args)
            runs[name].append((overall, inference))
            print(f"round {round_ + 1} {name:20s} {overall:6.1f} ms (inference {inference:.1f})", flush=True)
    rows = {
        name: {
            "overall_ms": statistics.median(run[0] for run in values),
            "inference_ms": statistics.median(run[1] for run in values),
            "runs_overall_ms": [run[0] for run in values],
        }
        for name, values in runs.items()
    }
    slowest = max(rows, key=lambda name: rows[name]["overall_ms"])
    over = sorted(name for name, row in rows.items() if row["overall_ms"] > 50.0)
    print(f"medians over {args.rounds} rounds; slowest: {slowest} {rows[slowest]['overall_ms']:.1f} ms; over 50 ms: "
          f"{over or 'none'}; {len(rows)} frames on {machine}")  # fmt: skip
    if args.json:
        report = {"machine": machine, "threads": args.threads, "backend": args.backend, "rounds": args.rounds}
        Path(args.json).write_text(json.dumps({**report, "frames": rows}, indent=2) + "\n")


if __name__ == "__main__":
    main()
