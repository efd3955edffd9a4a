"""Warm plans of several source trees or backends side by side: ``binpick timing`` runs in turn.

Run:  git worktree add --detach /tmp/before COMMIT
      python benchmarks/bench_warm_ab.py --arm 0.3.0=/tmp/before/src --arm fp32=src:onnx \\
          --arm int8=src:auto --rounds 2 [--threads 1] [--real 0] [--json out.json]

Each arm (``LABEL=SRC[:BACKEND]``) runs ``python -m binpick timing --json`` (both synthetic frames)
with ``PYTHONPATH`` = its tree (and ``--backend BACKEND``), the arms in turn, ``--rounds`` times;
with ``--real K`` the arms whose tree has ``timing --depth`` also time the ARC camera-K frame of
``../shared/realdata`` (trees before 0.4 time synthetic frames only).  Prints, for the shipped
6-DoF configuration of every frame, each arm's median over rounds of the per-run medians (overall
and inference, ms) and its ratio to the first arm, with the machine.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
REAL = ROOT / ".." / "shared" / "realdata" / "arc" / "parallel-jaw-grasping_"
BINS = ROOT / "tests" / "data"


def _real_arguments(camera: int) -> list[str]:
    return [
        "--depth", f"{REAL}input-{camera}.depth.png", "--depth-unit", "0.1mm",
        "--intrinsics", f"{REAL}camera-{camera}.intrinsics.txt", "--color", f"{REAL}input-{camera}.color.png",
        "--pose", f"{REAL}camera-{camera}.pose.txt", "--bin", str(BINS / f"arc_camera{camera}_bin.json"),
    ]  # fmt: skip


def _timing(source: str, backend: str | None, extra: list[str]) -> dict:
    command = [sys.executable, "-m", "binpick", "timing", "--json", *extra]  # both synthetic frames: the default
    command += ["--backend", backend] if backend else []
    env = {**os.environ, "PYTHONPATH": str(Path(source).resolve())}
    done = subprocess.run(command, capture_output=True, text=True, env=env)
    if done.returncode != 0:
        raise SystemExit(f"{source}: {done.stderr.strip().splitlines()[-1]}")
    return json.loads(done.stdout)


def _shipped(result: dict) -> dict:
    """{frame: (overall, inference) [ms]} of the shipped 6-DoF configuration in a timing result."""
    rows = result["configurations"]
    rows = rows.items() if isinstance(rows, dict) else rows
    return {
        name.split("/")[0]: (row["overall"]["median"], row["inference"]["median"])
        for name, row in rows
        if name.endswith("/shipped/6dof")
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--arm", action="append", required=True, help="LABEL=SRC[:BACKEND]")
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--threads", type=int, help="ONNX Runtime's threads (trees that take --threads)")
    parser.add_argument("--real", type=int, choices=[0, 1], help="also the ARC camera-K frame")
    parser.add_argument("--json")
    args = parser.parse_args()
    arms = []
    for text in args.arm:
        label, _, where = text.partition("=")
        source, _, backend = where.partition(":")
        has_frames = '"--threads"' in (Path(source) / "binpick" / "cli" / "timing.py").read_text()  # 0.4 on
        extra = ["--threads", str(args.threads)] if args.threads and has_frames else []
        extra += _real_arguments(args.real) if args.real is not None and has_frames else []
        arms.append((label, source, backend or None, extra))
    samples: dict = {label: {} for label, *_ in arms}
    machine = None
    for round_ in range(args.rounds):
        for label, source, backend, extra in arms:
            result = _timing(source, backend, extra)
            machine = result.get("machine", machine)
            for frame, values in _shipped(result).items():
                samples[label].setdefault(frame, []).append(values)
            print(f"round {round_ + 1}, {label}: {_shipped(result)}", flush=True)
    report = {"machine": machine, "threads": args.threads, "rounds": args.rounds, "arms": {}}
    first = arms[0][0]
    for label, *_ in arms:
        report["arms"][label] = {
            frame: {
                "overall_ms": statistics.median(v[0] for v in values),
                "inference_ms": statistics.median(v[1] for v in values),
            }
            for frame, values in samples[label].items()
        }
    for frame in sorted({f for arm in report["arms"].values() for f in arm}):
        cells = []
        for label, *_ in arms:
            row = report["arms"][label].get(frame)
            if row:
                base = report["arms"][first].get(frame)
                ratio = f" ({row['overall_ms'] / base['overall_ms']:.2f}x)" if base and label != first else ""
                cells.append(f"{label} {row['overall_ms']:.1f} / {row['inference_ms']:.1f}{ratio}")
        print(f"{frame}: " + "; ".join(cells))
    print(f"overall / inference ms, medians over {args.rounds} rounds, on {machine}")
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=2) + "\n")


if __name__ == "__main__":
    main()
