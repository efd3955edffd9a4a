"""Planner variants compared grasp by grasp on the same scenes: paired, so small differences show.

Run:  python benchmarks/paired_grasps.py --variant base --variant planar:mode=planar
      --variant upright:b_gain=0,c_gain=0 [--model sim-6dof-v8] [--scenario 20-of-30] [--episodes 10]
      [--first-seed 5100000] [--json out.json]

Episode grasp rates of two planners differ by a few points on development scenes, about as much as
the noise: after the first different grasp the scenes differ too.  Here the first variant (the
driver) runs ``n of m`` episodes on development scenes (seeds 5,000,000 on).  Before each of its
grasps the scene is saved (:meth:`binpick.sim.world.SimCell.snapshot`); every other variant plans on
the same frame, with the same history of the episode, executes its grasp, and the scene is restored.
So every attempt gives one outcome per variant on identical scenes, and a difference between two
variants is judged by the attempts where exactly one of them succeeded (a sign test).

A variant is ``LABEL[:KEY=VALUE,...]``: KEY is ``model`` (a checkpoint folder or shipped model;
default ``--model``; ``A+B`` plans with the mean of their rewards), ``rotations`` (how many angles the network is shown; default the model's),
``mc_passes`` and ``mc_k`` (rate by the mean minus ``mc_k`` standard deviations of ``mc_passes``
Monte-Carlo dropout passes; torch), ``mode`` (6dof or planar), ``refine`` or ``smoothing`` (fields of :class:`binpick.planner.PlannerConfig`) or a field of
:class:`binpick.lateral.LateralConfig` (a JSON value);
values not given are those the model plans with by default (:func:`binpick.planner.card_controller`).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import warnings

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402

from binpick.eval.scenarios import SCENARIOS, scenario_cell  # noqa: E402
from binpick.config import ConfigError, replaced_from_text  # noqa: E402
from binpick.eval.episode import PlannerPolicy, run_episode  # noqa: E402
from binpick.model.backend import load_model  # noqa: E402
from binpick.pretrained import model_folder  # noqa: E402
from binpick.planner import Planner, PlannerConfig  # noqa: E402


class MeanOfModels:
    """Several reward models of one architecture as one: the mean of their rewards (the first's card)."""

    def __init__(self, models):
        self.models = models
        self.card = models[0].card

    def rewards(self, batch: np.ndarray) -> np.ndarray:
        return np.mean([model.rewards(batch) for model in self.models], axis=0)


class DropoutLowerBound:
    """A reward model rated pessimistically where it matters: its ``top`` best output cells get the
    mean minus ``k`` standard deviations of their rewards over ``passes`` forward passes of the torch
    network with dropout on (Monte-Carlo dropout), the other cells their reward minus ``k`` times the
    median of those deviations.  Cells the network is unsure about, where the best of many noisy
    estimates is most likely too high, so rank lower.  For experiments."""

    def __init__(self, model, torch_model, passes: int, k: float, top: int = 300):
        self.model, self.passes, self.k, self.top = model, passes, k, top
        self.card = model.card
        self.network = torch_model.backend.network
        self.network.eval()
        for module in self.network.modules():  # dropout on, batch norm still in inference mode
            if "Dropout" in type(module).__name__:
                module.train()

    def rewards(self, batch: np.ndarray) -> np.ndarray:
        import torch

        rewards = self.model.rewards(batch)
        primitives = rewards.shape[1]
        cells = np.argsort(-rewards.max(axis=1).ravel())[: self.top]
        k, i, j = np.unravel_index(cells, (rewards.shape[0], *rewards.shape[2:]))
        size, stride = self.card.window_size, self.card.network.stride
        windows = np.stack([batch[a, :, b * stride:b * stride + size, c * stride:c * stride + size] for a, b, c in zip(k, i, j)])
        torch.manual_seed(int(abs(float(batch.sum())) * 1e3) % (2**31))  # the same frame, the same masks
        with torch.inference_mode():
            x = torch.from_numpy(np.ascontiguousarray(windows)).repeat(self.passes, 1, 1, 1)
            samples = torch.sigmoid(self.network(x)[:, :primitives, 0, 0]).numpy().reshape(self.passes, len(cells), primitives)
        spread = samples.std(axis=0)  # (top, primitives)
        lowered = rewards - self.k * float(np.median(spread))
        lowered[k, :, i, j] = samples.mean(axis=0) - self.k * spread
        return np.clip(lowered, 0.0, 1.0).astype(np.float32)


def planner_variant(text: str, default_model: str, gripper, bin) -> tuple[str, Planner]:
    """(label, planner) from ``LABEL[:KEY=VALUE,...]`` (see the module docstring)."""
    label, _, options = text.partition(":")
    items = dict(item.partition("=")[::2] for item in filter(None, options.split(",")))
    names = items.pop("model", default_model).split("+")
    passes, k = int(items.pop("mc_passes", 0)), float(items.pop("mc_k", 1.0))
    models = [load_model(model_folder(name)) for name in names]
    model = models[0] if len(models) == 1 else MeanOfModels(models)
    if passes:
        model = DropoutLowerBound(model, load_model(model_folder(names[0]), backend="torch"), passes, k)
    if "rotations" in items:  # how many angles a the network is shown (as binpick bench --rotations)
        model.card = dataclasses.replace(model.card, rotations=int(items.pop("rotations")))
    mode = model.card.trained_for
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", "the model was trained with other controller settings")
        lateral = Planner(model, gripper, bin, PlannerConfig(mode=mode)).config.lateral
        mode = items.pop("mode", mode)
        refine, smoothing = int(items.pop("refine", 0)), float(items.pop("smoothing", 0.0))
        try:
            lateral = replaced_from_text(lateral, items, f"variant {label!r}")
        except ConfigError as error:
            raise SystemExit(f"{error} (or 'model', 'mc_passes', 'mc_k', 'rotations', 'mode', 'refine', 'smoothing')") from None
        return label or "base", Planner(model, gripper, bin, PlannerConfig(mode=mode, lateral=lateral, refine=refine,
                                                                      smoothing=smoothing))


def sign_test(wins: int, losses: int) -> float:
    """Two-sided p-value of ``wins`` against ``losses`` under a fair coin (exact binomial)."""
    n = wins + losses
    if n == 0:
        return 1.0
    tail = sum(math.comb(n, k) for k in range(0, min(wins, losses) + 1)) / 2.0 ** n
    return min(1.0, 2.0 * tail)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", default="sim-6dof-v8", help="checkpoint folder or shipped model")
    parser.add_argument("--variant", action="append", required=True,
                        help="LABEL[:KEY=VALUE,...]; the first one drives the episodes (repeat for more)")
    parser.add_argument("--scenario", default="20-of-30", choices=sorted(SCENARIOS),
                        help="the binpick bench scenario whose cell, objects, n and m to use")
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--objects", help="object set or mesh folder (default: the scenario's)")
    parser.add_argument("--first-seed", type=int, default=5_100_000)
    parser.add_argument("--remember", type=int, default=5, help="PlannerPolicy.remember (0: none)")
    parser.add_argument("--json", help="also write every attempt's outcomes to this file")
    args = parser.parse_args()
    if args.first_seed < 1_000_000:
        parser.error("--first-seed below 1,000,000 would use benchmark scenes")

    scenario = SCENARIOS[args.scenario]
    cell, planning_bin = scenario_cell(scenario, args.first_seed, args.objects)
    variants = [planner_variant(text, args.model, cell.config.gripper, planning_bin) for text in args.variant]
    labels = [label for label, _ in variants]
    if len(set(labels)) != len(labels):
        parser.error("variant labels must differ")
    rows: list[dict] = []  # one per driver attempt: each variant's outcome on the same scene

    for seed in range(args.first_seed, args.first_seed + args.episodes):
        policies = [PlannerPolicy(planner, np.random.default_rng(seed), "greedy", remember=args.remember)
                    for _, planner in variants]

        def driver(frame, history, policies=policies, seed=seed):
            snapshot = cell.snapshot()
            row = {"seed": seed, "attempt": len(history)}
            for (label, _), policy in zip(variants[1:], policies[1:]):
                command = policy(frame, history)
                if command is None:
                    row[label] = None
                    continue
                outcome = cell.execute(command)
                row[label] = None if outcome.unstable else int(outcome.reward)
                pose = policy.last.grasps[0].pose_plane
                row[label + "_bc"] = [round(pose.b, 3), round(pose.c, 3)]
                cell.restore(snapshot)
            rows.append(row)
            return policies[0](frame, history)

        def record(result, outcome):
            rows[-1][labels[0]] = None if outcome.unstable else int(outcome.reward)

        result = run_episode(cell, driver, scenario.n, scenario.m, seed, on_attempt=record,
                             max_consecutive_failures=scenario.max_consecutive_failures)
        print(f"seed {seed}: {labels[0]} {result.successes}/{result.attempts} ({result.stopped_because})", flush=True)

    complete = [r for r in rows if all(r.get(label) is not None for label in labels)]
    print(f"\n{len(complete)} scenes on which every variant attempted a grasp (of {len(rows)})")
    print(f"{'variant':16s} {'grasp rate':>14s} {'vs ' + labels[0]:>22s} {'sign test p':>12s}")
    for label in labels:
        successes = sum(r[label] for r in complete)
        wins = sum(r[label] > r[labels[0]] for r in complete)
        losses = sum(r[label] < r[labels[0]] for r in complete)
        rate = f"{successes}/{len(complete)} {100 * successes / max(len(complete), 1):.1f}%"
        print(f"{label:16s} {rate:>14s} {f'+{wins} / -{losses}':>22s} {sign_test(wins, losses):12.3f}")
    if args.json:
        with open(args.json, "w") as handle:
            json.dump({"model": args.model, "variants": args.variant, "scenario": args.scenario,
                       "objects": args.objects or scenario.objects, "first_seed": args.first_seed, "episodes": args.episodes,
                       "rows": rows}, handle, indent=1)


if __name__ == "__main__":
    main()
