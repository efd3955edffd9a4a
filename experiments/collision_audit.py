"""Grasps the planner called collision-free against what the simulated gripper touched on the way in.

    MUJOCO_GL=egl python experiments/collision_audit.py --scenario 20-of-30 --episodes 5 \\
        [--first-seed 0] [--objects ycb] [--lateral FIELD=JSON ...] [--out results/collision_audit/20-of-30.json]

Runs the benchmark's episodes (the default model and controller, greedy, benchmark seeds from
``--first-seed``, the scenario's objects or ``--objects``, a set or a mesh folder: a measurement, no
decision is taken on it; ``--lateral`` changes fields of the model's controller, e.g.
``swept_wall_check=true``) and records for every executed grasp
its ``collision_free`` flag from the planner and the kinds of geometry the gripper touched before
the grasp closed (``GraspOutcome.collisions``: wall, floor, table, object).  A grasp is counted as
colliding when it touched a wall, the floor or the table (objects are what a grasp is for).
Issue 32's target: no grasp reported ``collision_free: true`` that collides.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from binpick import config as config_io
from binpick.eval.episode import run_episode
from binpick.eval.scenarios import SCENARIOS, scenario_cell
from binpick.info import provenance
from binpick.lateral import LateralConfig
from binpick.model.backend import load_reward_model
from binpick.planner import Planner, PlannerConfig, card_controller
from binpick.planner.policy import PlannerPolicy
from binpick.pretrained import DEFAULT_FOR_KIND

HARD = {"wall", "floor", "table"}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="20-of-30", choices=sorted(SCENARIOS))
    parser.add_argument("--episodes", type=int, default=5)
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--objects", help="an object set or mesh folder instead of the scenario's")
    parser.add_argument("--lateral", nargs="*", default=[], help="FIELD=JSON changes to the controller")
    parser.add_argument("--out")
    args = parser.parse_args()
    scenario = SCENARIOS[args.scenario]
    model = load_reward_model(DEFAULT_FOR_KIND[scenario.model_kind])
    records = []
    for seed in range(args.first_seed, args.first_seed + args.episodes):
        cell, planning_bin = scenario_cell(scenario, seed, objects=args.objects)
        settings = PlannerConfig(mode=scenario.mode, lateral=controller(model, args.lateral))
        planner = Planner(model, cell.gripper, planning_bin, settings)
        policy = PlannerPolicy(planner, np.random.default_rng(seed))

        def record(result, outcome, policy=policy, seed=seed):
            grasp = policy.last.grasps[0]
            touched = sorted(set(outcome.collisions) & HARD)
            records.append({"seed": seed, "collision_free": grasp.collision_free, "touched": touched,
                            "reward": outcome.reward, "b": grasp.pose_plane.b, "c": grasp.pose_plane.c})  # fmt: skip

        run_episode(cell, policy, scenario.n, scenario.m, seed, on_attempt=record,
                    max_consecutive_failures=scenario.max_consecutive_failures)  # fmt: skip
    free = [r for r in records if r["collision_free"]]
    summary = {
        "scenario": args.scenario,
        "grasps": len(records),
        "reported_collision_free": len(free),
        "collision_free_but_touched": sum(bool(r["touched"]) for r in free),
        "reported_colliding": len(records) - len(free),
        "reported_colliding_and_touched": sum(bool(r["touched"]) for r in records if not r["collision_free"]),
        "touched_by_kind": {k: sum(k in r["touched"] for r in free) for k in sorted(HARD)},
    }
    print(json.dumps(summary))
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        report = {"summary": summary, "args": vars(args), "grasps": records, "provenance": provenance()}
        Path(args.out).write_text(json.dumps(report, indent=1) + "\n")


def controller(model, changes: list[str]) -> LateralConfig | None:
    """The model's own controller with ``changes`` (FIELD=JSON each), or None (the planner's choice) without any."""
    if not changes:
        return None
    items = dict(change.partition("=")[::2] for change in changes)
    return config_io.replaced_from_text(card_controller(model.card) or LateralConfig(), items, "--lateral")


if __name__ == "__main__":
    main()
