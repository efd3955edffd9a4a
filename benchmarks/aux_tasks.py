"""Fig. 7 of the paper: validation BCE of the grasp reward with auxiliary regression tasks, by training-set size.

Run:  python benchmarks/aux_tasks.py --store runs/6dof/attempts.sqlite --out results/aux_tasks.csv
      [--sizes 1000 3000 9000] [--steps 1500]

Variants: no auxiliary head, the final gripper width, the controller's lateral angles (b, c), both
(paper Sec. IV-D).  Each variant is trained from scratch with the same seed on the first N attempts
of the training scenes and scored on one fixed set of held-out scenes (the store's validation
side, by the same scene hash the learning loop uses), so sizes and variants are comparable.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import time
from pathlib import Path

import numpy as np

from binpick.data.store import AttemptStore
from binpick.learn.train import TrainConfig, ranking_auc, executed_rewards, train_network, validation_bce
from binpick.learn.windows import split_by_scene, windows_from_attempts
from binpick.model.inputs import InputConfig
from binpick.model.network import architecture

VARIANTS = {"none": (False, False), "width": (False, True), "lateral": (True, False), "both": (True, True)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--store", required=True)
    parser.add_argument("--out", required=True)
    parser.add_argument("--sizes", type=int, nargs="+", default=[1000, 3000, 9000])
    parser.add_argument("--steps", type=int, default=1500)
    parser.add_argument("--learning-rate", type=float, default=1e-3)
    args = parser.parse_args()

    with AttemptStore(args.store, readonly=True) as store:
        attempts = store.attempts()
    base = architecture("fast")
    windows = windows_from_attempts(attempts, base.receptive_field, InputConfig())
    train_index, validation_index = split_by_scene(windows.scene)
    validation = windows.subset(validation_index)
    print(f"{len(attempts)} attempts: {len(train_index)} training windows, {len(validation)} held-out windows")
    rows = []
    for size in args.sizes:
        subset = windows.subset(train_index[train_index < size])
        for variant, (lateral, width) in VARIANTS.items():
            config = dataclasses.replace(base, aux_lateral=lateral, aux_width=width)
            started = time.perf_counter()
            network, _ = train_network(subset, config, TrainConfig(learning_rate=args.learning_rate, steps=args.steps))
            bce = validation_bce(network, validation)
            auc = ranking_auc(executed_rewards(network, validation), validation.reward)
            rows.append({"variant": variant, "attempts": size, "train_windows": len(subset),
                         "validation_windows": len(validation), "validation_bce": bce, "validation_auc": auc,
                         "steps": args.steps, "seconds": time.perf_counter() - started})
            print(f"  {size:6d} attempts, {variant:8s}: validation BCE {bce:.4f}, AUC {auc:.3f} "
                  f"({rows[-1]['seconds']:.0f} s)", flush=True)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with open(out, "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    print(f"wrote {out}; mean BCE by variant: " + ", ".join(
        f"{v} {np.mean([r['validation_bce'] for r in rows if r['variant'] == v]):.4f}" for v in VARIANTS))


if __name__ == "__main__":
    main()
