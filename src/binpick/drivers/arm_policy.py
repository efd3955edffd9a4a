"""An episode policy with a real arm's reach and time: of the planner's ranked grasps, the first the
arm can follow is executed, the others counted by reason, and each pick timed under the arm's
joint limits (:mod:`binpick.drivers.reach`, :mod:`binpick.drivers.cycle`).

The arm starts at its home posture and drops each object at ``place`` (a posture), where its next
pick starts.  Used by ``binpick bench --robot`` and ``experiments/arm_cycle.py``.
"""

from __future__ import annotations

import numpy as np

from ..cell import GraspCommand
from ..planner.waypoints import WaypointConfig, robot_waypoints
from .cycle import ArmLimits, pick_phases
from .reach import ArmReach

__all__ = ["ArmPolicy", "arm_summary", "place_posture", "PLACE_TURN"]

PLACE_TURN = 1.2
"""The place posture: the home posture turned this far about the first joint [rad] (a bin beside)."""


def place_posture(reach: ArmReach) -> np.ndarray:
    """(nq,) joint positions [rad] where the arm drops its objects: home turned by :data:`PLACE_TURN`."""
    place = reach.home.copy()
    place[0] += PLACE_TURN
    return place


class ArmPolicy:
    """Wraps a :class:`~binpick.planner.policy.PlannerPolicy` (planning several grasps) for ``reach``."""

    def __init__(self, inner, reach: ArmReach, T_base_world: np.ndarray, bin, limits: ArmLimits):
        self.inner, self.reach, self.T_base_world, self.bin, self.limits = inner, reach, T_base_world, bin, limits
        self.place = place_posture(reach)
        self.posture = reach.home.copy()
        self.rejections: dict[str, int] = {}
        self.phases: list[dict] = []
        """Seconds per phase of every executed pick (:func:`binpick.drivers.cycle.pick_phases`)."""

    @property
    def plan_ms(self) -> list[float]:
        return self.inner.plan_ms

    def __call__(self, frame, history) -> GraspCommand | None:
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


def arm_summary(policies: list[ArmPolicy], successes: int) -> dict:
    """Picks per hour (planning in series, and overlapped with the move to the place posture), the
    median seconds per phase and the rejections over the episodes of ``policies``."""
    arm = sum(sum(p.values()) for policy in policies for p in policy.phases)
    plan = sum(ms / 1e3 for policy in policies for ms in policy.plan_ms)
    waiting = 0.0
    for policy in policies:
        moves = [p["to_place"] + p["open"] for p in policy.phases]
        waiting += sum(max(0.0, ms / 1e3 - move) for ms, move in zip(policy.plan_ms, moves))
    phases = [p for policy in policies for p in policy.phases]
    rejections: dict[str, int] = {}
    for policy in policies:
        for reason, count in policy.rejections.items():
            rejections[reason] = rejections.get(reason, 0) + count
    return {
        "arm_s": arm,
        "plan_s": plan,
        "picks_per_hour_serial": 3600 * successes / (arm + plan) if arm + plan else float("nan"),
        "picks_per_hour_overlapped": 3600 * successes / (arm + waiting) if arm + waiting else float("nan"),
        "median_phase_s": {n: float(np.median([p[n] for p in phases])) for n in sorted({n for p in phases for n in p})},
        "rejections": rejections,
    }
