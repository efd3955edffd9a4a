"""``binpick bench``: the grasp rate of a named scenario in the simulator (the paper's Table I).

``binpick bench SCENARIO`` runs one scenario in the simulator on benchmark seeds (``seed``,
``seed + 1``, ... -- below 1,000,000, never a training seed) until at least ``attempts`` grasp
attempts have been made, and reports the grasp rate (successes / attempts, without object
replacement), its binomial standard error, the per-episode rows, and everything that produced
them (resolved configs, model card).  Policies: ``model`` (the planner with a trained network:
greedy, after a failure one of the best five, as in the paper), ``random`` (uniformly random
planar grasps over objects, through the same controller) and ``heuristic`` (model-free: the highest
point across its narrow side), so every number has a floor beside it.

The scenarios are in :mod:`binpick.eval.scenarios`.
"""

from __future__ import annotations

import dataclasses
import math
import platform
import time
from dataclasses import dataclass

import numpy as np

from .. import __version__
from .. import config as config_io
from ..errors import ConfigError, UsageError
from ..info import package_versions, provenance
from .cells import held_out_cell
from .scenarios import BENCHMARK_SEED_LIMIT, SCENARIOS, Scenario, ScenarioCells

__all__ = ["BenchConfig", "run_bench", "POLICIES"]

POLICIES = ("model", "random", "heuristic")
"""Who chooses the planar grasp: the trained network, uniformly random, or the height heuristic."""


@dataclass(frozen=True)
class BenchConfig:
    """One ``binpick bench`` run."""

    scenario: str
    policy: str = "model"
    """``model``, ``random`` or ``heuristic``."""
    model: str | None = None
    """Checkpoint folder or shipped model name; None: the scenario's shipped model."""
    seed: int = 0
    """First episode's scene seed."""
    attempts: int = 100
    """Run episodes until at least this many attempts were made."""
    objects: str | None = None
    """Object set name or a folder of meshes; None: the scenario's."""
    backend: str = "auto"
    rotations: int | None = None
    """Rotations the network is shown (None: the model's own)."""
    lateral_policy: str = "model-based"
    """How b and c are chosen (:attr:`binpick.planner.PlannerConfig.lateral_policy`)."""
    robot: str | None = None
    """An arm (``fr3``) whose reach picks which of five planned grasps is executed and whose joint
    limits time each pick (:mod:`binpick.drivers.arm_policy`); None: the floating gripper only."""
    T_base_world: tuple | None = None
    """(4, 4) nested: where the cell's world lies in the arm's base frame (with ``robot``)."""
    arm_limits: str = "panda"
    """Joint limits that time the picks: ``panda`` or ``fr3`` (:mod:`binpick.drivers.cycle`)."""
    arm_physics: bool = False
    """With ``robot``: the arm's links move in the simulator's physics with the hand, each pick timed
    in simulated time and every link contact counted (:mod:`binpick.drivers.arm_physics`)."""

    def __post_init__(self) -> None:
        if self.scenario not in SCENARIOS:
            raise ConfigError(f"unknown scenario {self.scenario!r}; scenarios: {', '.join(SCENARIOS)}")
        if self.policy not in POLICIES:
            raise ConfigError(f"policy must be model, random or heuristic, got {self.policy!r}")
        if self.attempts < 1:
            raise ConfigError("attempts must be at least 1")
        if not 0 <= self.seed < BENCHMARK_SEED_LIMIT:
            raise ConfigError(f"benchmark seeds must lie in [0, {BENCHMARK_SEED_LIMIT}) (training seeds are above)")
        if self.robot is not None and self.T_base_world is None:
            raise ConfigError("a robot needs T_base_world: where the cell's world lies in its base frame")
        if self.arm_physics and self.robot is None:
            raise ConfigError("arm_physics needs a robot")
        if self.arm_limits not in ("panda", "fr3"):
            raise ConfigError(f"arm_limits must be panda or fr3, got {self.arm_limits!r}")
        if self.T_base_world is not None:
            object.__setattr__(self, "T_base_world", tuple(tuple(float(v) for v in row) for row in self.T_base_world))


def _standard_error(successes: int, attempts: int) -> float:
    if attempts == 0:
        return math.nan
    rate = successes / attempts
    return math.sqrt(rate * (1 - rate) / attempts)


def _reward_model(config: BenchConfig, scenario: Scenario, gripper):
    """(reward model, its name) for the policy."""
    from ..model.heuristic import HeightHeuristic

    if config.policy != "model":
        return HeightHeuristic(
            gripper.primitive_widths, finger_thickness=gripper.finger_thickness, finger_width=gripper.finger_width
        ), config.policy
    from ..model.backend import load_model
    from ..pretrained import DEFAULT_FOR_KIND, model_folder

    name = config.model or DEFAULT_FOR_KIND[scenario.model_kind]
    model = load_model(model_folder(name), config.backend)
    if config.rotations is not None:
        model.card = dataclasses.replace(model.card, rotations=config.rotations)
    return model, name


def _run_episodes(
    config: BenchConfig, scenario: Scenario, cells: ScenarioCells, log, arms=None
) -> tuple[list[dict], list[float]]:
    """Episodes on consecutive benchmark seeds until ``config.attempts`` attempts were made: (one row
    per episode, every plan's time [ms]).  ``cells(seed)`` gives the (cell, planner) of a seed;
    ``arms`` (:class:`_Arms`) wraps each episode's policy in the arm's."""
    from ..planner.policy import PlannerPolicy
    from .episode import run_episode

    selection = "uniform" if config.policy == "random" else "greedy"
    episodes, successes, attempts, plan_ms = [], 0, 0, []
    seed, empty_in_a_row = config.seed, 0
    while attempts < config.attempts:
        if seed >= BENCHMARK_SEED_LIMIT:
            raise UsageError("ran out of benchmark seeds")
        cell, planner = cells(seed)
        policy = PlannerPolicy(planner, np.random.default_rng(seed), selection)
        if arms is not None:
            policy = arms.policy(cell, policy)
        result = run_episode(
            cell, policy, scenario.n, scenario.m, seed, max_consecutive_failures=scenario.max_consecutive_failures
        )
        seed += 1
        successes += result.successes
        attempts += result.attempts
        plan_ms += policy.plan_ms
        row = result.to_dict()
        row["collisions"] = sum(bool(r["collisions"]) for r in row.pop("rows"))
        episodes.append(row)
        log(
            f"  episode {len(episodes):3d} (seed {result.seed}): {result.successes}/{result.attempts} "
            f"({result.stopped_because}); total {successes}/{attempts} = {100 * successes / max(attempts, 1):.1f}%"
        )
        empty_in_a_row = empty_in_a_row + 1 if result.attempts == 0 else 0
        if empty_in_a_row >= 20:
            log("  20 episodes in a row without a single attempt: the policy proposes nothing; stopping")
            break
    return episodes, plan_ms


def _object_counts(episodes: list[dict], attempts: int) -> dict:
    """Where the scenario's objects went besides the grasps: lost while dropping or while picking,
    not dropped (they did not fit the bin), carried two or more at once (double picks)."""
    lost_dropping = sum(e["lost_dropping"] for e in episodes)
    double_picks = sum(e["double_picks"] for e in episodes)
    return {
        "lost_dropping": lost_dropping,
        "lost_picking": sum(e["lost"] for e in episodes) - lost_dropping,
        "not_dropped": sum(e["not_dropped"] for e in episodes),
        "double_picks": double_picks,
        "double_pick_rate": double_picks / attempts if attempts else math.nan,
    }


def run_bench(config: BenchConfig, log=print, gripper=None, bin=None) -> dict:
    """Run a scenario (see the module docstring); returns the JSON-ready result.

    ``gripper`` / ``bin`` (optional) replace the scenario's (users' own hardware); the resolved ones
    are in the result's ``config.sim``.
    """
    from ..planner import Planner, PlannerConfig

    scenario = SCENARIOS[config.scenario]
    objects = config.objects or scenario.objects
    grasps = 5 if config.robot else 1  # with an arm: the first of five that it can reach
    planner_config = PlannerConfig(mode=scenario.mode, grasps=grasps, lateral_policy=config.lateral_policy)

    names = {}

    def planner_for(cell, planning_bin):
        model, names["model"] = _reward_model(config, scenario, cell.config.gripper)
        return Planner(model, cell.config.gripper, planning_bin, planner_config)

    cells = ScenarioCells(scenario, planner_for, objects, gripper, bin)
    cell, planner = cells(config.seed)
    sim_config = cell.config
    model_name = names["model"]
    started = time.perf_counter()
    log(f"{scenario.name}: {scenario.description}; policy {config.policy} ({model_name}), objects '{objects}'")
    arms = _Arms(config) if config.robot else None
    episodes, plan_ms = _run_episodes(config, scenario, cells, log, arms)
    successes, attempts = sum(e["successes"] for e in episodes), sum(e["attempts"] for e in episodes)
    objects_total = sum(e["objects"] for e in episodes)
    return {
        "scenario": scenario.name,
        "description": scenario.description,
        "policy": config.policy,
        "model": model_name,
        "grasp_rate": successes / attempts if attempts else math.nan,
        "standard_error": _standard_error(successes, attempts),
        "successes": successes,
        "attempts": attempts,
        "episodes_run": len(episodes),
        "declutter_rate": successes / objects_total if objects_total else math.nan,
        "lost_objects": sum(e["lost"] for e in episodes),
        **_object_counts(episodes, attempts),
        "plan_ms_median": float(np.median(plan_ms)) if plan_ms else math.nan,
        **({"arm": arms.summary(successes)} if arms else {}),
        "seconds": time.perf_counter() - started,
        "paper": {"grasp_rate": scenario.paper_rate, "attempts": scenario.paper_attempts},
        "episodes": episodes,
        "config": _resolved(config, scenario, planner, sim_config),
    }


def _resolved(config: BenchConfig, scenario: Scenario, planner, sim_config) -> dict:
    """Everything that produced a bench result: the settings, the cells, the model card, the code."""
    card = getattr(planner.model, "card", None)
    return {
        "bench": config_io.to_dict(config),
        "scenario": config_io.to_dict(scenario),
        "planner": config_io.to_dict(planner.config),
        "sim": config_io.to_dict(sim_config),
        "held_out_cells": {name: config_io.to_dict(held_out_cell(name)) for name in scenario.cells},
        "model_card": config_io.to_dict(card) if card is not None and config.policy == "model" else None,
        "binpick": __version__,
        "provenance": provenance(),
        "python": platform.python_version(),
        "packages": package_versions(),
    }


class _Arms:
    """The arm of ``config.robot``: a reach model per cell, and the episodes' arm policies."""

    def __init__(self, config: BenchConfig):
        from ..drivers.cycle import FR3_LIMITS, PANDA_LIMITS

        self.config, self.limits = config, {"panda": PANDA_LIMITS, "fr3": FR3_LIMITS}[config.arm_limits]
        self.T_base_world = np.array(config.T_base_world)
        self._reach: dict[int, object] = {}
        self.policies: list = []
        self.carriers: list = []

    def policy(self, cell, inner):
        from ..drivers.arm_policy import ArmPolicy
        from ..drivers.reach import ArmReach

        if id(cell) not in self._reach:
            self._reach[id(cell)] = ArmReach(self.config.robot, cell.bin, self.T_base_world)
            if self.config.arm_physics:
                self._carry(cell, self._reach[id(cell)])
        self.policies.append(ArmPolicy(inner, self._reach[id(cell)], self.T_base_world, cell.bin, self.limits))
        return self.policies[-1]

    def _carry(self, cell, reach) -> None:
        """The arm's links into the cell's physics, dropping at the arm policy's place posture."""
        from ..drivers.arm_physics import ArmCarrier

        self.carriers.append(ArmCarrier(reach, self.T_base_world, self.limits))
        cell.attach_carrier(self.carriers[-1])

    def summary(self, successes: int) -> dict:
        from ..drivers.arm_physics import physics_summary
        from ..drivers.arm_policy import arm_summary

        summary = {"robot": self.config.robot, "limits": self.config.arm_limits}
        summary.update(arm_summary(self.policies, successes))
        if self.config.arm_physics:
            plan_s = sum(ms / 1e3 for policy in self.policies for ms in policy.plan_ms)
            summary["physics"] = physics_summary(self.carriers, successes, plan_s)
        return summary
