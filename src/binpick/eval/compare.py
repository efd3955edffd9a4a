"""``binpick compare``: planner variants compared grasp by grasp on the same scenes (what decides what ships).

Episode grasp rates of two planners differ by a few points on development scenes, about as much as
the noise: after the first different grasp the scenes differ too.  Here the first variant (the
driver) runs ``n of m`` episodes of a scenario on development scenes (seeds between the benchmark's
and the training's).  Before each of its grasps the scene is saved
(:meth:`binpick.sim.world.SimCell.snapshot`); every other variant plans on the same frame, with the
same history of the episode, executes its grasp, and the scene is restored.  So every attempt gives
one outcome per variant on identical scenes, and a difference between two variants is judged by
the attempts where exactly one of them succeeded (a two-sided sign test).

A variant is ``LABEL[:KEY=VALUE,...]``: KEY is ``model`` (a checkpoint folder or shipped model;
default: the comparison's model; ``A+B`` plans with the mean of their rewards), ``rotations`` (how
many angles the network is shown), ``mode`` (6dof or planar), ``refine``, ``smoothing`` or
``lateral`` (``model-based`` or ``learned``), ``lateral_margin``, ``widest_penalty``, ``shallow_depth`` (fields of
:class:`binpick.planner.PlannerConfig`) or a
field of :class:`binpick.lateral.LateralConfig` (a JSON value).  Values not given are those the
model plans with by default (:func:`binpick.planner.card_controller`).
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from dataclasses import dataclass

import numpy as np

from .. import config as config_io
from ..errors import ConfigError
from ..info import provenance
from ..stats import sign_test
from .scenarios import DEVELOPMENT_SEEDS, SCENARIOS, ScenarioCells

__all__ = ["CompareConfig", "run_compare", "planner_variant", "sign_test", "summarize", "MeanOfModels"]

_VARIANT_KEYS = (
    "model",
    "rotations",
    "mode",
    "refine",
    "smoothing",
    "lateral",
    "lateral_margin",
    "widest_penalty",
    "shallow_depth",
)
"""Variant keys that are not fields of LateralConfig."""


@dataclass(frozen=True)
class CompareConfig:
    """One ``binpick compare`` run."""

    variants: tuple[str, ...]
    """``LABEL[:KEY=VALUE,...]`` each (see the module docstring); the first drives the episodes."""
    model: str = "sim-6dof-v8"
    """Checkpoint folder or shipped model that variants use unless they name their own."""
    scenario: str = "20-of-30"
    """The benchmark scenario whose cell, objects, n and m are used."""
    episodes: int = 10
    first_seed: int = 5_100_000
    """Scene seed of the first episode; development seeds only."""
    objects: str | None = None
    """Object set or mesh folder (None: the scenario's)."""
    remember: int = 5
    """``PlannerPolicy.remember``: failed grasps of the episode each policy avoids (0: none)."""

    def __post_init__(self) -> None:
        if len(self.variants) < 1:
            raise ConfigError("give at least one variant")
        labels = [variant_label(text) for text in self.variants]
        if len(set(labels)) != len(labels):
            raise ConfigError(f"variant labels must differ, got {labels}")
        if self.scenario not in SCENARIOS:
            raise ConfigError(f"unknown scenario {self.scenario!r}; scenarios: {', '.join(SCENARIOS)}")
        if self.episodes < 1:
            raise ConfigError("episodes must be at least 1")
        low, high = DEVELOPMENT_SEEDS
        if not low <= self.first_seed <= high - self.episodes:
            raise ConfigError(
                f"development scene seeds lie in [{low:,}, {high:,}): below are benchmark scenes, "
                f"above training scenes; got first seed {self.first_seed:,} for {self.episodes} episodes"
            )


class MeanOfModels:
    """Several reward models of one architecture as one: the mean of their rewards (the first's card)."""

    def __init__(self, models):
        self.models = models
        self.card = models[0].card

    def rewards(self, batch: np.ndarray) -> np.ndarray:
        """(N, M, H', W') float32 mean reward of the models for a batch (N, C, S, S) float32."""
        return np.mean([model.rewards(batch) for model in self.models], axis=0)


def variant_label(text: str) -> str:
    """The label of a variant ``LABEL[:KEY=VALUE,...]`` (``base`` when empty)."""
    return text.partition(":")[0] or "base"


def planner_variant(text: str, default_model: str, gripper, bin):
    """(label, Planner) from ``LABEL[:KEY=VALUE,...]`` (see the module docstring)."""
    from ..model.backend import load_model
    from ..planner import Planner, PlannerConfig
    from ..pretrained import model_folder

    _, _, options = text.partition(":")
    items = dict(item.partition("=")[::2] for item in filter(None, options.split(",")))
    models = [load_model(model_folder(name)) for name in items.pop("model", default_model).split("+")]
    model = models[0] if len(models) == 1 else MeanOfModels(models)
    if "rotations" in items:  # how many angles a the network is shown (as binpick bench --rotations)
        model.card = dataclasses.replace(model.card, rotations=int(items.pop("rotations")))
    mode = model.card.trained_for
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", "the model was trained with other controller settings")
        lateral = Planner(model, gripper, bin, PlannerConfig(mode=mode)).config.lateral
        mode = items.pop("mode", mode)
        refine, smoothing = int(items.pop("refine", 0)), float(items.pop("smoothing", 0.0))
        policy = items.pop("lateral", "model-based")
        margin = float(items.pop("lateral_margin", 0.0))
        penalty = float(items.pop("widest_penalty", 0.0))
        shallow = float(items.pop("shallow_depth", 0.0))
        try:
            lateral = config_io.replaced_from_text(lateral, items, f"variant {variant_label(text)!r}")
        except ConfigError as error:
            raise ConfigError(f"{error} (or one of {', '.join(_VARIANT_KEYS)})") from None
        planner_config = PlannerConfig(
            mode=mode,
            lateral=lateral,
            refine=refine,
            smoothing=smoothing,
            lateral_policy=policy,
            lateral_margin=margin,
            widest_penalty=penalty,
            shallow_depth=shallow,
        )
        return variant_label(text), Planner(model, gripper, bin, planner_config)


def _paired_episode(cell, variants, scenario, seed: int, remember: int, rows: list[dict]):
    """One episode driven by the first variant; every other variant tries each scene and it is restored.

    Appends one row per driver attempt to ``rows``: ``{seed, attempt, LABEL: 0/1/None, LABEL_bc: [b, c],
    LABEL_touched: [what the gripper touched on the way in]}`` (the driver's angles are not recorded).
    """
    from ..planner.policy import PlannerPolicy
    from .episode import run_episode

    labels = [label for label, _ in variants]
    policies = [
        PlannerPolicy(planner, np.random.default_rng(seed), "greedy", remember=remember) for _, planner in variants
    ]

    def driver(frame, history):
        snapshot = cell.snapshot()
        row = {"seed": seed, "attempt": len(history)}
        for label, policy in zip(labels[1:], policies[1:]):
            command = policy(frame, history)
            if command is None:
                row[label] = None
                continue
            outcome = cell.execute(command)
            row[label] = None if outcome.unstable else int(outcome.reward)
            pose = policy.last.grasps[0].pose_plane
            row[label + "_bc"] = [round(pose.b, 3), round(pose.c, 3)]
            row[label + "_touched"] = list(outcome.collisions)
            cell.restore(snapshot)
        rows.append(row)
        return policies[0](frame, history)

    def record(result, outcome):
        rows[-1][labels[0]] = None if outcome.unstable else int(outcome.reward)
        rows[-1][labels[0] + "_touched"] = list(outcome.collisions)

    return run_episode(
        cell,
        driver,
        scenario.n,
        scenario.m,
        seed,
        on_attempt=record,
        max_consecutive_failures=scenario.max_consecutive_failures,
    )


def summarize(rows: list[dict], labels: list[str]) -> dict:
    """Per variant, on the scenes where every variant attempted a grasp: successes, and wins and
    losses against the first variant with the sign test's p-value."""
    complete = [r for r in rows if all(r.get(label) is not None for label in labels)]
    table = []
    for label in labels:
        wins = sum(r[label] > r[labels[0]] for r in complete)
        losses = sum(r[label] < r[labels[0]] for r in complete)
        successes = sum(r[label] for r in complete)
        table.append(
            {
                "variant": label,
                "successes": successes,
                "scenes": len(complete),
                "grasp_rate": successes / len(complete) if complete else math.nan,
                "wins": wins,
                "losses": losses,
                "sign_test_p": sign_test(wins, losses),
            }
        )
    return {"scenes": len(complete), "attempts": len(rows), "variants": table}


def run_compare(config: CompareConfig, log=print) -> dict:
    """Run the paired comparison (see the module docstring); returns the JSON-ready result."""
    scenario = SCENARIOS[config.scenario]
    cells = ScenarioCells(
        scenario,
        lambda cell, bin: [planner_variant(text, config.model, cell.config.gripper, bin) for text in config.variants],
        config.objects,
    )
    cell, variants = cells(config.first_seed)
    labels = [label for label, _ in variants]
    rows: list[dict] = []
    for seed in range(config.first_seed, config.first_seed + config.episodes):
        cell, variants = cells(seed)
        result = _paired_episode(cell, variants, scenario, seed, config.remember, rows)
        log(f"seed {seed}: {labels[0]} {result.successes}/{result.attempts} ({result.stopped_because})")
    return {
        "summary": summarize(rows, labels),
        "rows": rows,
        "config": {
            "compare": config_io.to_dict(config),
            "sim": config_io.to_dict(cell.config),
            "planners": {label: config_io.to_dict(planner.config) for label, planner in variants},
            "binpick": provenance(),
        },
    }
