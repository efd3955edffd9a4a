"""Picks per hour with a real arm's kinematics: the simulated cell's episodes, each grasp checked
with the FR3's IK and collision model and timed under the arm's joint limits.

    MUJOCO_GL=egl python experiments/arm_cycle.py --scenario 20-of-30 --episodes 5 --limits panda \
        --out results/arm_cycle_20-of-30.json

The robot stands with its base ``--base-distance`` (0.5 m) behind the bin's centre, at the height
of its floor (``T_base_world``); it drops each object at a place posture (its home posture turned 1.2 rad about
the first joint).  The policy is the benchmark's (:class:`binpick.planner.policy.PlannerPolicy`,
five grasps planned): of its ranked grasps the first the arm can follow is executed
(:class:`ReachablePolicy`); the others are counted by reason.  Picks per hour: successes over the
arm's time (:mod:`binpick.drivers.cycle`, a lower bound: no jerk limits, no settling) plus the
planning time measured here, in series, and with planning during the move to the place posture.
Benchmark seeds from 0 (no decision is taken on these numbers).
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from binpick.cell import GraspCommand
from binpick.drivers.cycle import FR3_LIMITS, PANDA_LIMITS, pick_phases
from binpick.drivers.reach import ArmReach
from binpick.eval.episode import run_episode
from binpick.eval.scenarios import SCENARIOS, scenario_cell
from binpick.geometry import make_transform
from binpick.info import provenance
from binpick.model.backend import load_reward_model
from binpick.planner import Planner, PlannerConfig
from binpick.planner.policy import PlannerPolicy
from binpick.planner.waypoints import WaypointConfig, robot_waypoints
from binpick.pretrained import DEFAULT_MODEL


class ReachablePolicy:
    """The first of the inner policy's ranked grasps that the arm can follow, timed."""

    def __init__(self, inner: PlannerPolicy, reach: ArmReach, bin, limits, place: np.ndarray, T_base_world):
        self.inner, self.reach, self.bin, self.limits, self.place = inner, reach, bin, limits, place
        self.T_base_world = T_base_world
        self.posture = reach.home.copy()
        self.rejections: dict[str, int] = {}
        self.phases: list[dict] = []

    def __call__(self, frame, history):
        if self.inner(frame, history) is None:
            return None
        for grasp in self.inner.last.grasps:
            plan = robot_waypoints(grasp, self.T_base_world, self.bin, WaypointConfig())
            problem, postures = self.reach.follow([np.array(w["T_base"]) for w in plan["waypoints"]], self.posture)
            if problem is None:
                opening, speed = plan["gripper"]["opening"], plan["gripper"]["speed"]
                self.phases.append(pick_phases(postures, self.posture, self.place, opening, speed, self.limits))
                self.posture = self.place
                return GraspCommand(grasp.T_world_grasp, grasp.width, grasp.primitive)
            reason = problem.split(":")[0]
            self.rejections[reason] = self.rejections.get(reason, 0) + 1
        return None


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
    limits = type(limits)(limits.velocity, limits.acceleration, args.dynamics)
    scenario, model = SCENARIOS[args.scenario], load_reward_model(DEFAULT_MODEL)
    T_base_world = make_transform(np.eye(3), (args.base_distance, 0.0, 0.0))
    rows, total = [], {"attempts": 0, "successes": 0, "arm_s": 0.0, "plan_s": 0.0, "overlapped_s": 0.0}
    rejections: dict[str, int] = {}
    for seed in range(args.episodes):
        cell, planning_bin = scenario_cell(scenario, seed)
        planner = Planner(model, cell.gripper, planning_bin, PlannerConfig(mode=scenario.mode, grasps=5))
        reach = ArmReach("fr3", cell.bin, T_base_world)
        place = reach.home.copy()
        place[0] += 1.2
        inner = PlannerPolicy(planner, np.random.default_rng(seed))
        policy = ReachablePolicy(inner, reach, cell.bin, limits, place, T_base_world)
        result = run_episode(cell, policy, scenario.n, scenario.m, seed)
        arm = [sum(p.values()) for p in policy.phases]
        plan = [ms / 1e3 for ms in policy.inner.plan_ms]
        moves = [p["to_place"] + p["open"] for p in policy.phases]
        total["attempts"] += result.attempts
        total["successes"] += result.successes
        total["arm_s"] += sum(arm)
        total["plan_s"] += sum(plan)
        total["overlapped_s"] += sum(arm) + sum(max(0.0, s - m) for s, m in zip(plan, moves))
        for reason, count in policy.rejections.items():
            rejections[reason] = rejections.get(reason, 0) + count
        rows.append({"seed": seed, **result.to_dict(), "phases_s": policy.phases, "rejections": policy.rejections})
        print(
            f"seed {seed}: {result.successes}/{result.attempts}, arm {sum(arm):.1f} s, plan {sum(plan):.1f} s, "
            f"rejected {policy.rejections}",
            flush=True,
        )
    summary = _summary(total, rejections, rows)
    print(json.dumps(summary, indent=2))
    if args.out:
        with open(args.out, "w") as handle:
            json.dump(
                {"summary": summary, "args": vars(args), "episodes": rows, "provenance": provenance()}, handle, indent=2
            )


def _summary(total: dict, rejections: dict, rows: list) -> dict:
    phases = [p for row in rows for p in row["phases_s"]]
    names = sorted({name for p in phases for name in p})
    return {
        **total,
        "grasp_rate": total["successes"] / max(total["attempts"], 1),
        "picks_per_hour_serial": 3600 * total["successes"] / max(total["arm_s"] + total["plan_s"], 1e-9),
        "picks_per_hour_overlapped": 3600 * total["successes"] / max(total["overlapped_s"], 1e-9),
        "median_phase_s": {name: float(np.median([p[name] for p in phases if name in p])) for name in names},
        "rejections": rejections,
    }


if __name__ == "__main__":
    main()
