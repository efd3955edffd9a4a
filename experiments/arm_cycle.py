"""Picks per hour with a real arm's kinematics: the simulated cell's episodes, each grasp checked
with the FR3's IK and collision model and timed under the arm's joint limits.

    MUJOCO_GL=egl python experiments/arm_cycle.py --scenario 20-of-30 --episodes 5 --limits panda \
        --out results/arm_cycle_20-of-30.json

(``binpick bench SCENARIO --robot fr3 --base-pose F`` gives the same figures for a benchmark row;
this script keeps every pick's phases per episode.)  The robot stands with its base
``--base-distance`` (0.5 m) behind the bin's centre, at the height of its floor; it drops each
object at a place posture (:data:`binpick.drivers.arm_policy.PLACE_TURN`).  The policy is the
benchmark's with five grasps planned; of them the first the arm can follow is executed
(:class:`binpick.drivers.arm_policy.ArmPolicy`), the others counted by reason.  Benchmark seeds
from 0 (no decision is taken on these numbers).
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from binpick.drivers.arm_policy import ArmPolicy, arm_summary
from binpick.drivers.cycle import FR3_LIMITS, PANDA_LIMITS, ArmLimits
from binpick.drivers.reach import ArmReach
from binpick.eval.episode import run_episode
from binpick.eval.scenarios import SCENARIOS, scenario_cell
from binpick.geometry import make_transform
from binpick.info import provenance
from binpick.model.backend import load_reward_model
from binpick.planner import Planner, PlannerConfig
from binpick.planner.policy import PlannerPolicy
from binpick.pretrained import DEFAULT_MODEL


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="20-of-30", choices=sorted(SCENARIOS))
    parser.add_argument("--episodes", type=int, default=5)
    parser.add_argument("--limits", default="panda", choices=["panda", "fr3"])
    parser.add_argument("--dynamics", type=float, default=1.0, help="share of the joint limits used")
    parser.add_argument("--base-distance", type=float, default=0.5, help="robot base to the bin's centre [m]")
    parser.add_argument("--out")
    args = parser.parse_args()
    limits = {"panda": PANDA_LIMITS, "fr3": FR3_LIMITS}[args.limits]
    limits = ArmLimits(limits.velocity, limits.acceleration, args.dynamics)
    scenario, model = SCENARIOS[args.scenario], load_reward_model(DEFAULT_MODEL)
    T_base_world = make_transform(np.eye(3), (args.base_distance, 0.0, 0.0))
    rows, policies, attempts, successes = [], [], 0, 0
    for seed in range(args.episodes):
        cell, planning_bin = scenario_cell(scenario, seed)
        planner = Planner(model, cell.gripper, planning_bin, PlannerConfig(mode=scenario.mode, grasps=5))
        inner = PlannerPolicy(planner, np.random.default_rng(seed))
        policy = ArmPolicy(inner, ArmReach("fr3", cell.bin, T_base_world), T_base_world, cell.bin, limits)
        result = run_episode(cell, policy, scenario.n, scenario.m, seed)
        policies.append(policy)
        attempts, successes = attempts + result.attempts, successes + result.successes
        rows.append({"seed": seed, **result.to_dict(), "phases_s": policy.phases, "rejections": policy.rejections})
        arm, plan = sum(sum(p.values()) for p in policy.phases), sum(policy.plan_ms) / 1e3
        print(f"seed {seed}: {result.successes}/{result.attempts}, arm {arm:.1f} s, plan {plan:.1f} s, "
              f"rejected {policy.rejections}", flush=True)  # fmt: skip
    summary = {"attempts": attempts, "successes": successes, "grasp_rate": successes / max(attempts, 1)}
    summary.update(arm_summary(policies, successes))
    print(json.dumps(summary, indent=2))
    if args.out:
        with open(args.out, "w") as handle:
            json.dump(
                {"summary": summary, "args": vars(args), "episodes": rows, "provenance": provenance()}, handle, indent=2
            )


if __name__ == "__main__":
    main()
