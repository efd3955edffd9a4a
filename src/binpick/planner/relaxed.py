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
from ..model.selection import near_any

__all__ = ["FALLBACK_CANDIDATES", "fallback_indices", "relaxed_grasps"]

FALLBACK_CANDIDATES = 4
"""Per grasp asked for, how many too-shallow candidates the fallback tries (some of them fail the
collision checks when adapted again)."""


def fallback_indices(too_shallow: Iterable[int], candidates, count: int, radius: float) -> list[int]:
    """The first ``FALLBACK_CANDIDATES * count`` of the ``too_shallow`` indices whose centres lie
    ``radius`` [m] (the planner's ``nms_radius``; 0: any) from those taken before them."""
    taken, centres = [], []
    for n in too_shallow:
        if len(taken) >= FALLBACK_CANDIDATES * count:
            break
        centre = (float(candidates.x[n]), float(candidates.y[n]))
        if not (radius > 0 and near_any(centre, centres, radius)):
            taken.append(n)
            centres.append(centre)
    return taken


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
