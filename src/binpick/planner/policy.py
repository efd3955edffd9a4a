"""Policies over a planner: which grasp to try next, given what happened so far in an episode.

:class:`PlannerPolicy` is the evaluation policy of the paper (Sec. IV-B): the planner's best grasp,
and after a failed attempt one of its five best, so that a deterministic policy does not repeat the
same failure.  The five best output cells are mostly one grasp seen at neighbouring pixels and
angles, and a failed grasp that disturbs nothing leaves the scene as it was, so the policy also
keeps the TCPs of the grasps that failed since the last success (at most ``remember`` of them) and
asks the planner to avoid them (``Planner.plan(avoid=...)``); when that leaves no grasp, it plans
once more without.  The benchmarks and the planning service use it alike.
"""

from __future__ import annotations

from typing import Callable

from ..cell import GraspCommand
from ..frame import RGBDFrame

__all__ = ["Policy", "PlannerPolicy"]

Policy = Callable[[RGBDFrame, list], GraspCommand | None]
"""policy(frame, history) -> the next grasp, or None when it has nothing to propose; ``history``
is the list of this episode's earlier (command, outcome) pairs (e.g. to take one of the best 5 after
a failure, as the paper does)."""


class PlannerPolicy:
    """A :data:`Policy` from a :class:`binpick.planner.Planner` (see the module docstring).

    ``selection``: ``greedy`` (after a failure ``top_k``), or any other method of
    :mod:`binpick.model.selection` used for every attempt (``uniform``: the random baseline).
    ``last`` is the latest :class:`binpick.planner.PlanResult` and ``last_frame`` the frame it was
    planned on; ``plan_ms`` every planning time [ms].
    """

    def __init__(self, planner, rng, selection: str = "greedy", remember: int = 5):
        self.planner, self.rng, self.selection, self.remember = planner, rng, selection, remember
        self.last = None
        self.last_frame: RGBDFrame | None = None
        self.plan_ms: list[float] = []

    def __call__(self, frame: RGBDFrame, history: list) -> GraspCommand | None:
        failed = bool(history) and history[-1][1].reward == 0
        method = ("top_k" if failed else "greedy") if self.selection == "greedy" else self.selection
        avoid = []  # TCPs of the failures since the last success, newest first
        for command, outcome in reversed(history):
            if outcome.reward or len(avoid) >= self.remember:
                break
            if not outcome.unstable:  # an unstable attempt rebuilt the scene
                avoid.append(command.T_world_grasp[:3, 3])
        self.last, self.last_frame = self.planner.plan(frame, self.rng, selection=method, avoid=avoid), frame
        if avoid and not self.last.grasps:
            self.last = self.planner.plan(frame, self.rng, selection=method)
        self.plan_ms.append(self.last.timing_ms["overall"])
        if not self.last.grasps:
            return None
        grasp = self.last.grasps[0]
        return GraspCommand(grasp.T_world_grasp, grasp.width, grasp.primitive)
