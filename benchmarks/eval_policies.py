"""Grasp rate of policies on "n out of m" episodes in the simulator (a first cut of ``binpick bench``).

Run:  python benchmarks/eval_policies.py --model runs/6dof-v1/checkpoints/003000 [--episodes 10] [--n 5] [--m 20]

Policies, side by side on the same benchmark seeds (0 .. episodes-1, disjoint from the training
seeds, which start at 10,000,000): uniformly random grasps through the planner (the floor), the
model-free height heuristic, and each given checkpoint (greedy; after a failure one of the best 5,
as in the paper).  Grasp rate = successes / attempts over all episodes, with its binomial standard
error.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import time

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402

from binpick.cell import GraspCommand  # noqa: E402
from binpick.episode import run_episode  # noqa: E402
from binpick.gripper import Gripper  # noqa: E402
from binpick.model.heuristic import HeightHeuristic  # noqa: E402
from binpick.planner import Planner, PlannerConfig  # noqa: E402
from binpick.sim.scene import SimConfig  # noqa: E402
from binpick.sim.world import SimCell  # noqa: E402


def _policy(planner: Planner, selection: str, rng: np.random.Generator, timings: list):
    def policy(frame, history):
        failed = bool(history) and history[-1][1].reward == 0
        method = selection if selection == "uniform" else ("top_k" if failed else "greedy")
        result = planner.plan(frame, rng, selection=method)
        timings.append(result.timing_ms["overall"])
        if not result.grasps:
            return None
        grasp = result.grasps[0]
        return GraspCommand(grasp.T_world_grasp, grasp.width, grasp.primitive)
    return policy


def evaluate(name: str, model, selection: str, args, gripper: Gripper, mode: str = "6dof") -> dict:
    cell = SimCell(SimConfig(gripper=gripper), args.objects, count=args.m, seed=0)
    planner = Planner(model, gripper, cell.bin, PlannerConfig(mode=mode, grasps=1))
    successes = attempts = 0
    timings: list = []
    started = time.perf_counter()
    for seed in range(args.episodes):
        result = run_episode(cell, _policy(planner, selection, np.random.default_rng(seed), timings), args.n, args.m, seed)
        successes += result.successes
        attempts += result.attempts
    rate = successes / attempts if attempts else float("nan")
    error = math.sqrt(rate * (1 - rate) / attempts) if attempts else float("nan")
    return {"policy": name, "grasp_rate": rate, "standard_error": error, "successes": successes,
            "attempts": attempts, "episodes": args.episodes, "seconds": time.perf_counter() - started,
            "plan_ms_median": float(np.median(timings)) if timings else float("nan"),
            "rotations": model.card.rotations}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", action="append", default=[], help="checkpoint folder (repeatable)")
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--n", type=int, default=5)
    parser.add_argument("--m", type=int, default=20)
    parser.add_argument("--objects", default="train")
    parser.add_argument("--rotations", type=int, action="append", default=[],
                        help="evaluate the checkpoints also with this many rotations (repeatable)")
    parser.add_argument("--no-baselines", action="store_true", help="skip the random and heuristic rows")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    gripper = Gripper()
    from binpick.model.backend import load_model

    rows = [] if args.no_baselines else [
        evaluate("random", HeightHeuristic(gripper.primitive_widths, rotations=12), "uniform", args, gripper),
        evaluate("height heuristic", HeightHeuristic(gripper.primitive_widths), "greedy", args, gripper)]
    for folder in args.model:
        model = load_model(folder, "auto")
        for rotations in args.rotations or [model.card.rotations]:
            # The network scores windows; how many rotations it is shown is an inference setting.
            model.card = dataclasses.replace(model.card, rotations=rotations)
            rows.append(evaluate(f"{folder} ({rotations} rotations)", model, "greedy", args, gripper))
    if args.json:
        print(json.dumps(rows, indent=2))
        return
    print(f"{args.n} out of {args.m}, {args.episodes} episodes, objects '{args.objects}':")
    for row in rows:
        print(f"  {row['policy']:44s} {100 * row['grasp_rate']:5.1f} % +- {100 * row['standard_error']:.1f}"
              f"  ({row['successes']}/{row['attempts']}; plan {row['plan_ms_median']:.0f} ms median; {row['seconds']:.0f} s)")


if __name__ == "__main__":
    main()
