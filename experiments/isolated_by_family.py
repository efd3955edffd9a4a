"""Which object families a model fails on: one isolated object per scene, grasp rate per family.

Run:  python experiments/isolated_by_family.py [--model sim-6dof-v8] [--mode 6dof|planar] [--scenes 60]
      [--objects train]
      [--first-seed 5000000] [--json out.json]

Scenes come from development seeds (default 5,000,000 on): neither benchmark seeds (below 1,000,000)
nor training seeds (10,000,000 on), so looking at them chooses nothing on the benchmark.  Each scene
is a "1 out of 1" episode (attempt cap 11, greedy, then one of the best five after a failure, as in
``binpick bench``).  A family that is never picked fills the cap with failures, which is what drives
the grasp rate of the 1-object rows of Table I.
"""

from __future__ import annotations

import argparse
import json
import os
from collections import defaultdict

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402

from binpick.eval.episode import run_episode  # noqa: E402
from binpick.gripper import Gripper  # noqa: E402
from binpick.model.backend import load_model  # noqa: E402
from binpick.planner import Planner, PlannerConfig  # noqa: E402
from binpick.planner.policy import PlannerPolicy  # noqa: E402
from binpick.pretrained import model_folder  # noqa: E402
from binpick.sim.scene import SimConfig  # noqa: E402
from binpick.sim.world import SimCell  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", default="sim-6dof-v8", help="checkpoint folder or shipped model")
    parser.add_argument(
        "--mode", choices=["6dof", "planar"], help="controller mode (default: the one the model was trained for)"
    )
    parser.add_argument("--scenes", type=int, default=60)
    parser.add_argument("--objects", default="train", help="object set or mesh folder")
    parser.add_argument("--first-seed", type=int, default=5_000_000)
    parser.add_argument("--json", help="also write the per-family table to this file")
    args = parser.parse_args()
    if args.first_seed < 1_000_000:
        parser.error("--first-seed below 1,000,000 would use benchmark scenes")

    gripper = Gripper()
    model = load_model(model_folder(args.model))
    cell = SimCell(SimConfig(gripper=gripper), args.objects, count=1, seed=args.first_seed)
    planner = Planner(model, gripper, cell.bin, PlannerConfig(mode=args.mode or model.card.trained_for, grasps=1))
    families = defaultdict(lambda: {"scenes": 0, "picked": 0, "attempts": 0})
    for seed in range(args.first_seed, args.first_seed + args.scenes):
        result = run_episode(cell, PlannerPolicy(planner, np.random.default_rng(seed), "greedy"), 1, 1, seed)
        target = cell.state.objects[0]
        row = families[target.family]
        row["scenes"] += 1
        row["picked"] += result.successes
        row["attempts"] += result.attempts
        if not result.successes:
            print(
                f"  seed {seed}: {target.name} not picked in {result.attempts} attempts ({result.stopped_because})",
                flush=True,
            )
    print(f"{'family':10s} {'scenes':>6s} {'picked':>6s} {'attempts':>8s} {'grasp rate':>10s}")
    for family, row in sorted(families.items()):
        rate = row["picked"] / row["attempts"] if row["attempts"] else float("nan")
        row["grasp_rate"] = rate
        print(f"{family:10s} {row['scenes']:6d} {row['picked']:6d} {row['attempts']:8d} {100 * rate:9.1f}%")
    if args.json:
        with open(args.json, "w") as handle:
            json.dump(
                {
                    "model": args.model,
                    "objects": args.objects,
                    "first_seed": args.first_seed,
                    "scenes": args.scenes,
                    "families": families,
                },
                handle,
                indent=2,
            )


if __name__ == "__main__":
    main()
