"""The report's sections on a real arm: reach and picks per hour (``experiments/arm_cycle.py``), and
the arm executing in the physics (``binpick bench --robot fr3 --arm-physics``)."""

from __future__ import annotations

import json
from pathlib import Path

__all__ = ["section_arm", "section_arm_physics"]


def section_arm(folder: Path) -> list[str]:
    """Picks per hour with the FR3's reach and a real arm's joint limits (``experiments/arm_cycle.py``)."""
    runs = [json.loads(path.read_text()) for path in sorted(folder.glob("arm_cycle_*.json"))]
    if not runs:
        return []
    lines = [
        "",
        "## An arm in the loop: reach and picks per hour",
        "",
        "`python experiments/arm_cycle.py --scenario S --episodes N --limits panda [--base-distance D] --out "
        "results/arm_cycle_....json` (benchmark seeds from 0; of the planner's five ranked grasps the first the "
        "FR3 can follow, by IK and its collision model, is executed; the arm's time under the joint limits is a "
        "lower bound, so picks per hour are an upper bound).",
        "",
        "| scenario | limits | base to bin | grasp rate | picks/h (planning in series / overlapped) "
        "| median approach, lift, to place [s] | rejected |",
        "|---|---|---|---|---|---|---|",
    ]
    for run in runs:
        args, summary = run["args"], run["summary"]
        phases = summary["median_phase_s"]
        rejected = ", ".join(f"{reason} {count}" for reason, count in sorted(summary["rejections"].items())) or "none"
        lines.append(
            f"| {args['scenario']} | {args['limits']} | {args.get('base_distance', 0.5):g} m | "
            f"{summary['successes']}/{summary['attempts']} | {summary['picks_per_hour_serial']:.0f} / "
            f"{summary['picks_per_hour_overlapped']:.0f} | {phases['approach']:.2f}, {phases['lift']:.2f}, "
            f"{phases['to_place']:.2f} | {rejected} |"
        )
    return lines


def section_arm_physics(folder: Path) -> list[str]:
    """The FR3 executing the grasps in the physics (``binpick bench S --robot fr3 --arm-physics``)."""
    runs = [json.loads(path.read_text()) for path in sorted((folder / "arm_physics").glob("*.json"))]
    if not runs:
        return []
    lines = [
        "",
        "## The arm in the physics: link contacts and picks per hour in simulated time",
        "",
        "`binpick bench S --robot fr3 --base-pose F --arm-physics --attempts 100 --json "
        "results/arm_physics/....json` (benchmark seeds from 0; the FR3's links 0-7 move in the MuJoCo "
        "cell with the hand and push what they meet: joint motions to the pre-grasp and place postures at "
        "the arm's limits, the primitive's approach, closing and lift followed by IK; picks per hour count "
        "the simulated seconds of those phases and the planning, not the hand's opening at the place).",
        "",
        "| scenario | limits | base to bin | grasp rate | executed with an arm contact | refused "
        "| picks/h (simulated) | median to pre-grasp, approach, close, lift, to place [s] |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for run in runs:
        physics, settings = run["arm"]["physics"], run["config"]["bench"]
        phases = physics["median_phase_s"]
        lines.append(
            f"| {run['scenario']} | {settings['arm_limits']} | {settings['T_base_world'][0][3]:g} m | "
            f"{run['successes']}/{run['attempts']} | {physics['executed_with_contact']} of {physics['executed']} | "
            f"{physics['refused']} | {physics['picks_per_hour']:.0f} | "
            + ", ".join(f"{phases[p]:.2f}" for p in ("to_pre_grasp", "approach", "close", "lift", "to_place"))
            + " |"
        )
    return lines
