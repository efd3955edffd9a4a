"""A fingerprint of what the learning loop and the benchmark do, to show that a restructuring changed nothing.

Runs, at toy size and from fixed seeds, three learning runs (the home cell; randomized cells; a
learned-lateral run started from the first) and a few benchmark rows (the shipped default model,
the heuristic, a learned-lateral model, a held-out cell, the tilted camera), and writes one JSON
object: every stored attempt field by field (crops as SHA-256), every checkpoint's weights as
SHA-256, and every benchmark episode row.  Run it on two commits and compare the files::

    python experiments/behaviour_fingerprint.py --out /tmp/before.json   # on the old commit
    python experiments/behaviour_fingerprint.py --out /tmp/after.json    # on the new one
    python experiments/behaviour_fingerprint.py --compare /tmp/before.json /tmp/after.json

Timings (``timings``, ``seconds``, ``plan_ms_median``), paths and provenance fields are left out:
they differ from run to run by nature.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import sys
import tempfile
from dataclasses import replace
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

VOLATILE = {"timings", "seconds", "plan_ms_median", "wall_seconds", "train_seconds", "id", "created"}
"""Keys whose values differ between two identical runs (clock readings, row ids)."""


def _tiny_learn_config(attempts: int):
    from binpick.learn.schedule import Schedule
    from binpick.learn.train import TrainConfig
    from binpick.model.network import LayerSpec, architecture

    try:
        from binpick.learn.config import LearnConfig
    except ImportError:  # before the learning loop was split by concept
        from binpick.learn.loop import LearnConfig

    tiny = architecture(
        "fast", layers=(LayerSpec(4, 4, 1, 2), LayerSpec(4, 5), LayerSpec(4, 3, 2), LayerSpec(4, 3, 2), LayerSpec(4, 3))
    )
    return LearnConfig(
        attempts=attempts,
        network=tiny,
        rotations=6,
        train=TrainConfig(steps=5, batch_size=8),
        schedule=Schedule(random_attempts=6, boltzmann_until=14, retrain_every=6, curriculum=((0, 1), (6, 3))),
    )


def _ranges():
    try:
        from binpick.cell.ranges import CellRanges
    except ImportError:  # before the ranges moved beside the Cell protocol
        from binpick.sim.randomize import CellRanges
    return CellRanges(home_fraction=0.0, bin_side=(0.2, 0.3), sensors=("realsense-d435-640x480",))


def _digest(array) -> str | None:
    import numpy as np

    return None if array is None else hashlib.sha256(np.ascontiguousarray(array).tobytes()).hexdigest()[:16]


def _run_fingerprint(run: Path) -> dict:
    from binpick.data.store import AttemptStore

    with AttemptStore(run / "attempts.sqlite", readonly=True) as store:
        attempts = store.attempts()
    rows = []
    for attempt in attempts:
        row = {k: v for k, v in vars(attempt).items() if k not in VOLATILE and not k.startswith("crop")}
        row["crop_height"], row["crop_color"] = _digest(attempt.crop_height), _digest(attempt.crop_color)
        rows.append(row)
    weights = {
        folder.name: hashlib.sha256((folder / "weights.safetensors").read_bytes()).hexdigest()[:16]
        for folder in sorted((run / "checkpoints").glob("[0-9]" * 6))
    }
    return {"attempts": rows, "checkpoints": weights}


def _learn(out: Path, config) -> None:
    """``learn`` with the simulator's cell source (handed to the loop since 0.4; built inside before)."""
    from binpick.learn.loop import learn

    try:
        from binpick.cli.learn import simulator_source
    except ImportError:
        learn(out, config, log=lambda line: None)
        return
    learn(out, config, simulator_source(config), log=lambda line: None)


def learn_runs(root: Path) -> dict:
    """The three toy learning runs (see the module docstring)."""
    from binpick.lateral import LEARNED_VARIANTS
    from binpick.learn.schedule import Schedule

    home = _tiny_learn_config(14)
    _learn(root / "home", home)
    _learn(root / "cells", replace(home, attempts=12, cells=_ranges()))
    lateral = replace(
        home,
        attempts=20,
        seed=1,
        lateral_variants=LEARNED_VARIANTS,
        model_based_share=0.5,
        start_from=str(root / "home"),
        schedule=Schedule(random_attempts=0, boltzmann_until=20, retrain_every=6, curriculum=((0, 3),)),
    )
    _learn(root / "lateral", lateral)
    return {name: _run_fingerprint(root / name) for name in ("home", "cells", "lateral")}


BENCH_ROWS = (
    {"scenario": "1-of-5", "attempts": 6},
    {"scenario": "5-of-20", "attempts": 8, "policy": "heuristic"},
    {"scenario": "5-of-20", "attempts": 8, "model": "sim-lateral-v1", "lateral_policy": "learned"},
    {"scenario": "held-out-5-of-20", "attempts": 6},
    {"scenario": "camera-tilt", "attempts": 6},
)


def bench_rows() -> dict:
    from binpick.eval.bench import BenchConfig, run_bench

    rows = {}
    for row in BENCH_ROWS:
        result = run_bench(BenchConfig(**row), log=lambda line: None)
        label = "/".join(str(v) for v in row.values())
        rows[label] = {k: v for k, v in result.items() if k not in VOLATILE and k != "config"}
    return rows


def _differences(before, after, where: str = "") -> list[str]:
    """Where two fingerprints differ (paths into the JSON), the volatile keys left out."""
    if isinstance(before, dict) and isinstance(after, dict):
        keys = sorted(set(before) | set(after))
        return [d for k in keys if k not in VOLATILE for d in _differences(before.get(k), after.get(k), f"{where}/{k}")]
    if isinstance(before, list) and isinstance(after, list) and len(before) == len(after):
        return [d for i, (b, a) in enumerate(zip(before, after)) for d in _differences(b, a, f"{where}[{i}]")]
    return [] if before == after else [f"{where}: {before!r} != {after!r}"[:300]]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", help="write the fingerprint of this checkout here")
    parser.add_argument("--compare", nargs=2, metavar=("BEFORE", "AFTER"), help="compare two fingerprints")
    args = parser.parse_args(argv)
    if args.compare:
        before, after = (json.loads(Path(p).read_text()) for p in args.compare)
        differences = _differences(before, after)
        counted = sum(len(r["attempts"]) for r in before["learn"].values())
        print(
            f"{counted} attempts, {len(before['bench'])} bench rows compared field by field; "
            f"{len(differences)} differences"
        )
        print("\n".join(differences[:40]))
        return 1 if differences else 0
    with tempfile.TemporaryDirectory() as root:
        fingerprint = {"learn": learn_runs(Path(root)), "bench": bench_rows()}
    Path(args.out).write_text(json.dumps(fingerprint, indent=1, sort_keys=True, default=str))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
