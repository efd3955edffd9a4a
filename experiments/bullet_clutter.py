"""Clutter removal in a second simulator written by others (PyBullet), VGN's protocol, for shipped models.

Run:  python experiments/bullet_clutter.py [--model sim-6dof-v8] [--lateral learned] [--scene pile]
      [--rounds 20] [--objects 5] [--first-seed 0] [--json out.json]

A round (:class:`binpick.bullet.cell.BulletCell`, seed ``first_seed + k``) drops ``--objects`` of
PyBullet's own held-out meshes (``random_urdfs`` 900-999) onto a table; the planner picks until the
table is clear, it proposes nothing, or two grasps in a row fail (VGN's rule).  Reported as VGN
reports it: the grasp success rate (successes / attempts) and the declutter rate (objects removed
/ objects placed), with the binomial standard error, double picks (failures) and the median plan
time.  The planner plans for the table (no walls) with the default gripper, which the PyBullet hand
is built from.
"""

from __future__ import annotations

import argparse
import json
import math
import warnings

import numpy as np

from binpick.bullet.cell import BulletCell, BulletConfig
from binpick.eval.episode import run_episode
from binpick.info import machine, provenance
from binpick.model.backend import load_reward_model
from binpick.planner import Planner, PlannerConfig
from binpick.planner.policy import PlannerPolicy


def run(args) -> dict:
    cell = BulletCell(BulletConfig(scene=args.scene))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the table lies outside every shipped model's cells: known
        model = load_reward_model(args.model, "auto", cell.gripper)
        planner = Planner(model, cell.gripper, cell.bin, PlannerConfig(grasps=1, lateral_policy=args.lateral))
    rounds, plan_ms = [], []
    for k in range(args.rounds):
        seed = args.first_seed + k
        policy = PlannerPolicy(planner, np.random.default_rng(seed), "greedy")
        result = run_episode(cell, policy, args.objects, args.objects, seed, max_consecutive_failures=2)
        plan_ms += policy.plan_ms
        row = result.to_dict()
        rounds.append(
            {key: row[key] for key in ("seed", "successes", "attempts", "objects", "double_picks", "stopped_because")}
        )
        print(
            f"round {k + 1:3d} (seed {seed}): {result.successes}/{result.attempts} ({result.stopped_because})",
            flush=True,
        )
    cell.close()
    return _summary(args, rounds, plan_ms)


def _summary(args, rounds: list[dict], plan_ms: list[float]) -> dict:
    successes, attempts = sum(r["successes"] for r in rounds), sum(r["attempts"] for r in rounds)
    placed = sum(r["objects"] for r in rounds)
    rate = successes / attempts if attempts else math.nan
    return {
        "simulator": "pybullet",
        "scene": args.scene,
        "model": args.model,
        "lateral": args.lateral,
        "grasp_rate": rate,
        "standard_error": math.sqrt(rate * (1 - rate) / attempts) if attempts else math.nan,
        "successes": successes,
        "attempts": attempts,
        "declutter_rate": successes / placed if placed else math.nan,
        "double_picks": sum(r["double_picks"] for r in rounds),
        "plan_ms_median": float(np.median(plan_ms)) if plan_ms else math.nan,
        "rounds": rounds,
        "config": {**vars(args), "binpick": provenance(), "machine": machine()},
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", default="sim-6dof-v8")
    parser.add_argument("--lateral", default="model-based", choices=["model-based", "learned"])
    parser.add_argument("--scene", default="pile", choices=["pile", "packed"])
    parser.add_argument("--rounds", type=int, default=20)
    parser.add_argument("--objects", type=int, default=5)
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--json", help="write the result to this file")
    args = parser.parse_args()
    result = run(args)
    print(
        f"{args.model} ({args.lateral}), {args.scene}: grasp rate {100 * result['grasp_rate']:.1f} +- "
        f"{100 * result['standard_error']:.1f} % ({result['successes']}/{result['attempts']}), declutter "
        f"{100 * result['declutter_rate']:.1f} %, double picks {result['double_picks']}"
    )
    if args.json:
        with open(args.json, "w") as out:
            json.dump(result, out, indent=1, default=float)


if __name__ == "__main__":
    main()
