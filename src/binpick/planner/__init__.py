"""The planner: RGBD frame + camera model (+ bin) -> ranked, adapted, collision-checked 6-DoF grasps.

- :mod:`~binpick.planner.planner`: :class:`Planner`, the library's front door;
- :mod:`~binpick.planner.config`: :class:`PlannerConfig`, its settings (read-only once it is made);
- :mod:`~binpick.planner.result`: what a plan returns (:class:`PlanResult`, :class:`PlannedGrasp`);
- :mod:`~binpick.planner.card`: what it reads from a model's card (controller, openings, channels);
- :mod:`~binpick.planner.candidates`: one plan's candidates, their order and their poses;
- :mod:`~binpick.planner.policy`: :class:`PlannerPolicy`, which grasp to try next in an episode
  (the paper's retry policy, used by the benchmarks and the service).
"""

from .candidates import raised_cells
from .card import RewardChannels, card_controller
from .config import PlannerConfig
from .planner import Planner
from .policy import PlannerPolicy
from .result import PlannedGrasp, PlanResult, plan_report

__all__ = [
    "Planner",
    "PlannerConfig",
    "PlannedGrasp",
    "PlanResult",
    "PlannerPolicy",
    "RewardChannels",
    "card_controller",
    "plan_report",
    "raised_cells",
]
