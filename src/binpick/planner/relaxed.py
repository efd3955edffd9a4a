"""Grasps for a frame where no candidate passed every check: the too-shallow candidates tried again.

The planner's first pass records the candidates it rejected as too shallow (indices into the
plan's :class:`~binpick.planner.candidates.Candidates`, in selection order).  Where it accepted
none, they are adapted again under a relaxed check (``PlannerConfig.shallow_depth``: the depth
check with a smaller minimum; ``PlannerConfig.fallback``: without it) and those that pass are
returned marked ``relaxed: "too_shallow"`` (:class:`~binpick.planner.result.PlannedGrasp`).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable

from ..lateral import Rejection

__all__ = ["relaxed_grasps"]


def relaxed_grasps(adapt: Callable, indices: Iterable[int], candidates, to_grasp, count: int) -> list:
    """Up to ``count`` planned grasps of the candidates ``indices`` whose ``adapt(n)`` (an
    :class:`~binpick.lateral.Adaptation`) is accepted, in order, marked relaxed; ``to_grasp`` is the
    plan's :class:`~binpick.planner.candidates.GraspFrames`."""
    grasps: list = []
    for n in indices:
        result = adapt(n)
        if result.accepted:
            grasps.append(to_grasp(len(grasps), candidates, n, result, Rejection.TOO_SHALLOW.value))
            if len(grasps) >= count:
                break
    return grasps
