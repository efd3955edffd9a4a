"""Named benchmark scenarios (the paper's Table I and camera experiment, and the field's clutter protocol).

``binpick bench SCENARIO`` runs one scenario in the simulator on benchmark seeds (``seed``,
``seed + 1``, ... -- below 1,000,000, never a training seed) until at least ``attempts`` grasp
attempts have been made, and reports the grasp rate (successes / attempts, without object
replacement), its binomial standard error, the per-episode rows, and everything that produced
them (resolved configs, model card).  Policies: ``model`` (the planner with a trained network:
greedy, after a failure one of the best five, as in the paper), ``random`` (uniformly random
planar grasps over objects, through the same controller) and ``heuristic`` (model-free: the highest
point across its narrow side), so every number has a floor beside it.

Scenarios (``paper`` is the paper's Table I figure, real robot, where it has one):

=====================  =====  ===================================================================
name                   paper  what
=====================  =====  ===================================================================
1-of-1                 100    one known object
1-of-5                 99.0   1 of 5 known objects
5-of-20                96.3   5 of 20
20-of-30               92.1   20 of 30 (dense clutter)
planar                 95.2   20 of 30, planar model, planar grasps (b = c = 0)
planar+model           73.5   20 of 30, the planar model with the 6-DoF controller
short-fingers          90.9   5 of 20, fingers (4 cm) shorter than the walls (8 cm), 6-DoF
short-fingers-planar   37.0   the same, planar model and planar grasps
unknown-1-of-1         85.1   one object of the held-out families
unknown-5-of-20        81.7   5 of 20 held-out objects
camera-tilt            86.7   one flat object, camera tilted b = 0.4 rad, planning in the camera's
                              frame; the controller brings the grasp square to the floor (26/30)
camera-tilt-planar     0      the same without lateral adaption (0/30)
clutter                --     5 objects, no walls, a round ends after 2 failures in a row;
                              grasp success and declutter rate (as in VGN and its followers)
=====================  =====  ===================================================================

Deviation: the short-finger rows use the normal-finger models (the controller gets the short
gripper); the paper does not say whether it retrained.
"""

from __future__ import annotations

import dataclasses
import math
import platform
import time
from dataclasses import dataclass

import numpy as np

from . import __version__, config as config_io
from .info import package_versions

__all__ = ["Scenario", "SCENARIOS", "BenchConfig", "run_bench", "scenario_cell", "BENCHMARK_SEED_LIMIT"]

BENCHMARK_SEED_LIMIT = 1_000_000
"""Benchmark scene seeds stay below this; training seeds start at 10,000,000."""


@dataclass(frozen=True)
class Scenario:
    """One benchmark setting (see the module docstring)."""

    name: str
    description: str
    n: int
    """Objects to remove per episode."""
    m: int
    """Objects in the bin at the start of an episode."""
    objects: str = "train"
    mode: str = "6dof"
    """Controller mode: ``6dof`` or ``planar``."""
    model_kind: str = "6dof"
    """Which shipped model the ``model`` policy uses by default: the ``6dof`` or the ``planar`` one."""
    short_fingers: bool = False
    camera_tilt: float = 0.0
    """Camera tilt about the world x axis [rad]; planning is then in the camera's frame."""
    walls: bool = True
    max_consecutive_failures: int | None = None
    paper_rate: float | None = None
    """The paper's grasp rate for this row (Table I, real robot), or None."""
    paper_attempts: int | None = None


SCENARIOS: dict[str, Scenario] = {s.name: s for s in (
    Scenario("1-of-1", "one known object", 1, 1, paper_rate=1.0, paper_attempts=100),
    Scenario("1-of-5", "1 of 5 known objects", 1, 5, paper_rate=0.990, paper_attempts=101),
    Scenario("5-of-20", "5 of 20 known objects", 5, 20, paper_rate=0.963, paper_attempts=108),
    Scenario("20-of-30", "20 of 30 known objects (dense clutter)", 20, 30, paper_rate=0.921, paper_attempts=152),
    Scenario("planar", "20 of 30, planar model, planar grasps", 20, 30, mode="planar", model_kind="planar",
             paper_rate=0.952, paper_attempts=126),
    Scenario("planar+model", "20 of 30, planar model with the 6-DoF controller", 20, 30, model_kind="planar",
             paper_rate=0.735, paper_attempts=136),
    Scenario("short-fingers", "5 of 20, short fingers (4 cm < 8 cm walls), 6-DoF", 5, 20, short_fingers=True,
             paper_rate=0.909, paper_attempts=110),
    Scenario("short-fingers-planar", "5 of 20, short fingers, planar model and grasps", 5, 20, mode="planar",
             model_kind="planar", short_fingers=True, paper_rate=0.370, paper_attempts=108),
    Scenario("unknown-1-of-1", "one object of the held-out families", 1, 1, objects="test", paper_rate=0.851,
             paper_attempts=101),
    Scenario("unknown-5-of-20", "5 of 20 held-out objects", 5, 20, objects="test", paper_rate=0.817,
             paper_attempts=109),
    Scenario("camera-tilt", "one flat object on a table, camera tilted 0.4 rad, with lateral adaption", 1, 1,
             objects="flat", camera_tilt=0.4, walls=False, paper_rate=26 / 30, paper_attempts=30),
    Scenario("camera-tilt-planar", "the same without lateral adaption (planar grasps in the camera frame)", 1, 1,
             objects="flat", camera_tilt=0.4, walls=False, mode="planar", paper_rate=0.0, paper_attempts=30),
    Scenario("clutter", "5 objects, no walls, a round ends after 2 failures in a row (VGN-style)", 5, 5,
             walls=False, max_consecutive_failures=2),
)}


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

    def __post_init__(self) -> None:
        if self.scenario not in SCENARIOS:
            raise ValueError(f"unknown scenario {self.scenario!r}; scenarios: {', '.join(SCENARIOS)}")
        if self.policy not in ("model", "random", "heuristic"):
            raise ValueError(f"policy must be model, random or heuristic, got {self.policy!r}")
        if self.attempts < 1:
            raise ValueError("attempts must be at least 1")
        if not 0 <= self.seed < BENCHMARK_SEED_LIMIT:
            raise ValueError(f"benchmark seeds must lie in [0, {BENCHMARK_SEED_LIMIT}) (training seeds are above)")


def _standard_error(successes: int, attempts: int) -> float:
    if attempts == 0:
        return math.nan
    rate = successes / attempts
    return math.sqrt(rate * (1 - rate) / attempts)


def _reward_model(config: BenchConfig, scenario: Scenario, gripper):
    """(reward model, its name) for the policy."""
    from .model.heuristic import HeightHeuristic

    if config.policy != "model":
        return HeightHeuristic(gripper.primitive_widths, finger_thickness=gripper.finger_thickness,
                               finger_width=gripper.finger_width), config.policy
    from .model.backend import load_model
    from .models import DEFAULT_FOR_KIND, model_folder

    name = config.model or DEFAULT_FOR_KIND[scenario.model_kind]
    model = load_model(model_folder(name), config.backend)
    if config.rotations is not None:
        model.card = dataclasses.replace(model.card, rotations=config.rotations)
    return model, name


def scenario_cell(scenario: Scenario, seed: int, objects: str | None = None, gripper=None, bin=None):
    """(the simulated cell of ``scenario`` at scene ``seed``, the bin to plan in).

    ``objects`` (an object set or mesh folder), ``gripper`` and ``bin`` replace the scenario's when
    given.  The planning bin is the cell's, or, with a tilted camera, the same bin as the camera
    sees it (:meth:`binpick.workspace.Bin.facing_camera`).
    """
    from .gripper import Gripper
    from .sim.scene import SimConfig
    from .sim.world import SimCell
    from .workspace import Bin

    if gripper is None:
        gripper = Gripper().with_short_fingers() if scenario.short_fingers else Gripper()
    bin = bin or Bin()
    if not scenario.walls:
        bin = dataclasses.replace(bin, wall_height=0.0)
    sim_config = SimConfig(bin=bin, gripper=gripper, camera_tilt=scenario.camera_tilt)
    cell = SimCell(sim_config, objects or scenario.objects, count=scenario.m, seed=seed)
    planning_bin = cell.bin.facing_camera(cell.camera.camera.T_world_cam) if scenario.camera_tilt else cell.bin
    return cell, planning_bin


def run_bench(config: BenchConfig, log=print, gripper=None, bin=None) -> dict:
    """Run a scenario (see the module docstring); returns the JSON-ready result.

    ``gripper`` / ``bin`` (optional) replace the scenario's (users' own hardware); the resolved ones
    are in the result's ``config.sim``.
    """
    from .episode import PlannerPolicy, run_episode
    from .planner import Planner, PlannerConfig

    scenario = SCENARIOS[config.scenario]
    objects = config.objects or scenario.objects
    cell, planning_bin = scenario_cell(scenario, config.seed, objects, gripper, bin)
    sim_config, gripper = cell.config, cell.config.gripper
    model, model_name = _reward_model(config, scenario, gripper)
    planner_config = PlannerConfig(mode=scenario.mode, grasps=1)
    planner = Planner(model, gripper, planning_bin, planner_config)
    selection = "uniform" if config.policy == "random" else "greedy"
    started = time.perf_counter()
    episodes, successes, attempts, plan_ms = [], 0, 0, []
    seed, empty_in_a_row = config.seed, 0
    log(f"{scenario.name}: {scenario.description}; policy {config.policy} ({model_name}), objects '{objects}'")
    while attempts < config.attempts:
        if seed >= BENCHMARK_SEED_LIMIT:
            raise ValueError("ran out of benchmark seeds")
        policy = PlannerPolicy(planner, np.random.default_rng(seed), selection)
        result = run_episode(cell, policy, scenario.n, scenario.m, seed,
                             max_consecutive_failures=scenario.max_consecutive_failures)
        seed += 1
        successes += result.successes
        attempts += result.attempts
        plan_ms += policy.plan_ms
        row = result.to_dict()
        row["collisions"] = sum(bool(r["collisions"]) for r in row.pop("rows"))
        episodes.append(row)
        log(f"  episode {len(episodes):3d} (seed {result.seed}): {result.successes}/{result.attempts} "
            f"({result.stopped_because}); total {successes}/{attempts} = {100 * successes / max(attempts, 1):.1f}%")
        empty_in_a_row = empty_in_a_row + 1 if result.attempts == 0 else 0
        if empty_in_a_row >= 20:
            log("  20 episodes in a row without a single attempt: the policy proposes nothing; stopping")
            break
    objects_total = sum(e["objects"] for e in episodes)
    card = getattr(model, "card", None)
    return {
        "scenario": scenario.name, "description": scenario.description, "policy": config.policy, "model": model_name,
        "grasp_rate": successes / attempts if attempts else math.nan,
        "standard_error": _standard_error(successes, attempts),
        "successes": successes, "attempts": attempts, "episodes_run": len(episodes),
        "declutter_rate": successes / objects_total if objects_total else math.nan,
        "lost_objects": sum(e["lost"] for e in episodes),
        "plan_ms_median": float(np.median(plan_ms)) if plan_ms else math.nan,
        "seconds": time.perf_counter() - started,
        "paper": {"grasp_rate": scenario.paper_rate, "attempts": scenario.paper_attempts},
        "episodes": episodes,
        "config": {"bench": config_io.to_dict(config), "scenario": config_io.to_dict(scenario),
                   "planner": config_io.to_dict(planner.config), "sim": config_io.to_dict(sim_config),
                   "model_card": config_io.to_dict(card) if card is not None and config.policy == "model" else None,
                   "binpick": __version__, "python": platform.python_version(), "packages": package_versions()},
    }
