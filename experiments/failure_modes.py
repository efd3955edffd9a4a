"""Why grasps fail: every attempt of n-of-m episodes on development scenes, sorted into failure modes.

Run:  python experiments/failure_modes.py [--model sim-6dof-v8] [--scenario 20-of-30] [--n N] [--m M]
      [--episodes 4] [--objects train] [--first-seed 5100000] [--json out.json]

Scenes come from development seeds (5,000,000 on; see ``isolated_by_family.py``) of a ``binpick bench``
scenario (its cell: walls, camera tilt, fingers, objects); ``--n`` / ``--m`` / ``--objects`` replace
the scenario's.  Each failed attempt
gets one mode, checked in this order:

``unstable``      the physics went unstable (not counted as an attempt by ``binpick bench``);
``stopped high``  the approach stopped on a contact force more than 1 cm short of the planned TCP;
``empty close``   the fingers touched no object while closing;
``lost in lift``  the fingers touched an object while closing, but after the lift the jaws were
                  closed (at most ``SimConfig.min_hold_width`` apart);
``other``         the jaws stayed open on something that did not count (not lifted high enough,
                  or not from the pick bin).

Per attempt it also writes the planner's estimated reward, the primitive, the lateral angles b and c
and what the approach touched, so a mode can be related to what the model believed.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import warnings
from collections import Counter

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402

from binpick.config import ConfigError, replaced_from_text  # noqa: E402
from binpick.eval.episode import run_episode  # noqa: E402
from binpick.eval.scenarios import SCENARIOS, scenario_cell  # noqa: E402
from binpick.model.backend import load_model  # noqa: E402
from binpick.planner import Planner, PlannerConfig  # noqa: E402
from binpick.planner.policy import PlannerPolicy  # noqa: E402
from binpick.pretrained import model_folder  # noqa: E402

STOPPED_HIGH = 0.01
"""An approach that stops more than this short of the planned TCP [m] counts as ``stopped high``."""


def failure_mode(outcome, min_hold_width: float) -> str:
    """The failure mode of one :class:`binpick.cell.GraspOutcome` (see the module docstring);
    ``min_hold_width`` [m] is the cell's ``SimConfig.min_hold_width``."""
    if outcome.unstable:
        return "unstable"
    if outcome.reward:
        return "success"
    if outcome.stop_height > STOPPED_HIGH:
        return "stopped high"
    if not outcome.details.get("touched_before_lift"):
        return "empty close"
    if outcome.final_width <= min_hold_width:  # the jaws closed: the object slipped out
        return "lost in lift"
    return "other"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", default="sim-6dof-v8", help="checkpoint folder or shipped model")
    parser.add_argument("--mode", choices=["6dof", "planar"], help="controller mode (default: the model's)")
    parser.add_argument(
        "--scenario", default="20-of-30", choices=sorted(SCENARIOS), help="the binpick bench scenario whose cell to use"
    )
    parser.add_argument("--n", type=int, help="objects to pick per episode (default: the scenario's)")
    parser.add_argument("--m", type=int, help="objects in the bin (default: the scenario's)")
    parser.add_argument("--episodes", type=int, default=4)
    parser.add_argument("--objects", help="object set or mesh folder (default: the scenario's)")
    parser.add_argument("--first-seed", type=int, default=5_100_000)
    parser.add_argument(
        "--min-grasp-depth",
        type=float,
        help="LateralConfig.min_grasp_depth [m] to plan with (default: the model's controller; 0: off)",
    )
    parser.add_argument(
        "--lateral",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override one LateralConfig field (repeatable; JSON values), e.g. --lateral max_lateral_angle=0.3",
    )
    parser.add_argument("--max-candidates", type=int, help="PlannerConfig.max_candidates (default: its default)")
    parser.add_argument(
        "--remember", type=int, default=5, help="PlannerPolicy.remember: failed grasps the policy avoids (0: none)"
    )
    parser.add_argument("--json", help="also write every attempt to this file")
    args = parser.parse_args()
    if args.first_seed < 1_000_000:
        parser.error("--first-seed below 1,000,000 would use benchmark scenes")

    scenario = SCENARIOS[args.scenario]
    scenario = dataclasses.replace(scenario, n=args.n or scenario.n, m=args.m or scenario.m)
    cell, planning_bin = scenario_cell(scenario, args.first_seed, args.objects)
    gripper = cell.config.gripper
    model = load_model(model_folder(args.model))
    config = PlannerConfig(mode=args.mode or model.card.trained_for)
    if args.max_candidates is not None:
        config = dataclasses.replace(config, max_candidates=args.max_candidates)
    overrides = dict(item.partition("=")[::2] for item in args.lateral)
    if args.min_grasp_depth is not None:
        overrides["min_grasp_depth"] = str(args.min_grasp_depth)
    if overrides:
        lateral = Planner(model, gripper, planning_bin, config).config.lateral
        try:
            config = dataclasses.replace(config, lateral=replaced_from_text(lateral, overrides, "--lateral"))
        except ConfigError as error:
            parser.error(str(error))
    with warnings.catch_warnings():  # the check only rejects candidates; no need to warn about it here
        warnings.filterwarnings("ignore", "the model was trained with other controller settings")
        planner = Planner(model, gripper, planning_bin, config)
    attempts: list[dict] = []
    for seed in range(args.first_seed, args.first_seed + args.episodes):
        policy = PlannerPolicy(planner, np.random.default_rng(seed), "greedy", remember=args.remember)

        def record(result, outcome, seed=seed, policy=policy):
            grasp = policy.last.grasps[0]
            pose = grasp.pose_plane
            adaptation = planner.controller.adapt(
                policy.last.image, pose.x, pose.y, pose.a, grasp.primitive, planner.config.mode, planner.bin
            )
            attempts.append(
                {
                    "seed": seed,
                    "attempt": len(result.rows),
                    "mode": failure_mode(outcome, cell.config.min_hold_width),
                    "estimated_reward": round(float(grasp.reward), 4),
                    "primitive": int(grasp.primitive),
                    "b": round(float(grasp.pose_plane.b), 4),
                    "c": round(float(grasp.pose_plane.c), 4),
                    "stop_height": round(float(outcome.stop_height), 4),
                    # The controller's own prediction: how far above the commanded TCP a finger lands on
                    # something, and how deep below the centre's surface the fingertips then are [m].
                    "predicted_stop": round(adaptation.stop_height - adaptation.z, 4),
                    "predicted_depth": round(adaptation.surface_height - adaptation.stop_height, 4),
                    "touched": list(outcome.collisions),
                    "final_width": round(float(outcome.final_width), 4),
                    "relaxed": grasp.relaxed,
                    "plan_ms": round(policy.plan_ms[-1], 1),
                }
            )

        result = run_episode(
            cell,
            policy,
            scenario.n,
            scenario.m,
            seed,
            on_attempt=record,
            max_consecutive_failures=scenario.max_consecutive_failures,
        )
        why = f"; last plan's rejections: {policy.last.rejections}" if not policy.last.grasps else ""
        print(f"seed {seed}: {result.successes}/{result.attempts} ({result.stopped_because}{why})", flush=True)

    plan_ms = [a["plan_ms"] for a in attempts]
    print(
        f"planning time: median {np.median(plan_ms):.0f} ms, 95th percentile {np.percentile(plan_ms, 95):.0f} ms; "
        f"{sum(a['relaxed'] is not None for a in attempts)} fallback grasps (relaxed checks)"
    )
    modes = Counter(a["mode"] for a in attempts)
    total = sum(v for k, v in modes.items() if k != "unstable")
    print(f"{'mode':14s} {'attempts':>8s} {'share':>6s} {'mean est. reward':>16s}")
    for mode, count in modes.most_common():
        estimates = [a["estimated_reward"] for a in attempts if a["mode"] == mode]
        print(f"{mode:14s} {count:8d} {100 * count / max(total, 1):5.1f}% {np.mean(estimates):16.3f}")
    if args.json:
        with open(args.json, "w") as handle:
            json.dump(
                {
                    "model": args.model,
                    "lateral": dataclasses.asdict(planner.config.lateral),
                    "scenario": args.scenario,
                    "n": scenario.n,
                    "m": scenario.m,
                    "objects": args.objects or scenario.objects,
                    "first_seed": args.first_seed,
                    "episodes": args.episodes,
                    "attempts": attempts,
                },
                handle,
                indent=1,
            )


if __name__ == "__main__":
    main()
