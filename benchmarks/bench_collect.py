"""Collection throughput: attempts per hour with local collector processes and with Ray actors.

Each configuration runs ``binpick learn`` on a fresh run folder for ``--attempts`` uniformly random
grasps in the default cell (5 objects per scene, no retraining before the end), and the rate is
taken between the 25th attempt and the last (so Ray's start-up and the first scene's build are not
counted).  The same scenes in every configuration: the run seed is fixed.  The configurations run
in turn ``--repeats`` times (the machine's speed drifts by 20 % between minutes); medians are quoted.

    python benchmarks/bench_collect.py [--attempts 150] [--repeats 3] [--out results/bench_collect.json]
"""

from __future__ import annotations

import argparse
import json
import re
import statistics
import tempfile
import time
from dataclasses import replace
from pathlib import Path

from binpick.cli.learn import simulator_source
from binpick.learn.config import LearnConfig
from binpick.learn.loop import learn
from binpick.learn.schedule import Schedule

CONFIGURATIONS = (("processes", 1, None), ("processes", 2, None), ("ray", 1, "local"), ("ray", 2, "local"))


def _rate(attempts: int, workers: int, ray: str | None) -> float:
    """Attempts per hour between the 25th and the last attempt of one run."""
    schedule = Schedule(random_attempts=10 * attempts, boltzmann_until=20 * attempts, retrain_every=10 * attempts)
    settings = LearnConfig(
        attempts=attempts, schedule=replace(schedule, curriculum=((0, 5),)), workers=workers, ray=ray, seed=9
    )
    stamps: dict[int, float] = {}

    def log(line: str) -> None:
        found = re.match(r"\[\s*(\d+)/", line)
        if found:
            stamps[int(found.group(1))] = time.perf_counter()

    with tempfile.TemporaryDirectory() as folder:
        learn(Path(folder) / "run", settings, simulator_source(settings), log=log, progress_every=25)
    if ray is not None:
        import ray as ray_module

        ray_module.shutdown()
    counts = sorted(stamps)
    first, last = counts[0], counts[-1]
    return 3600.0 * (last - first) / (stamps[last] - stamps[first])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--attempts", type=int, default=150)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--out", default="results/bench_collect.json")
    args = parser.parse_args()
    rates: dict[tuple, list[float]] = {(path, workers): [] for path, workers, _ in CONFIGURATIONS}
    for _ in range(args.repeats):
        for path, workers, ray in CONFIGURATIONS:
            rates[(path, workers)].append(_rate(args.attempts, workers, ray))
            print(f"{path:9s} {workers} collector(s): {rates[(path, workers)][-1]:8.0f} attempts/h", flush=True)
    rows = [
        {"path": path, "collectors": workers, "attempts_per_hour": round(statistics.median(values)), "runs": values}
        for (path, workers), values in rates.items()
    ]
    by = {(r["path"], r["collectors"]): r["attempts_per_hour"] for r in rows}
    for row in rows:
        print(f"median {row['path']:9s} {row['collectors']}: {row['attempts_per_hour']} attempts/h")
    for workers in (1, 2):
        print(f"ray / processes with {workers}: {by[('ray', workers)] / by[('processes', workers)]:.3f}")
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps({"attempts": args.attempts, "rows": rows}, indent=2) + "\n")


if __name__ == "__main__":
    main()
