"""``binpick learn``: the self-supervised loop, resumable from what is on disk.

A run folder holds::

    config.json          the resolved LearnConfig (a resumed run must ask for the same)
    attempts.sqlite      every attempt (binpick.data.store), committed one by one
    checkpoints/NNNNNN/  the network retrained after NNNNNN attempts (safetensors + card)
    curve.csv            the learning curve: one row per retraining

Each attempt: observe the pick bin, plan with the current network and the schedule's selection
method (uniformly random grasps before the first model), execute the first accepted grasp, store
it with the orthographic crop around it.  Every ``retrain_every`` attempts the network is retrained
on all attempts so far (warm-started from the last one) and the collector switches to it.  An empty
bin, or too many attempts on one scene, starts a new scene (the bins are refilled).  Interrupting
the process loses at most the attempt in flight; the same command continues where it stopped.

Simplification (noted in the issue): collection and training alternate in one process here; the
paper trains in parallel with the robot.  Scene seeds are 10,000,000 + episode, disjoint from the
benchmark seeds (below 1,000,000).
"""

from __future__ import annotations

import csv
import json
import math
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from .. import config as config_io
from ..cell import GraspCommand
from ..data.store import Attempt, AttemptStore
from ..model.checkpoint import ModelCard, load_checkpoint, save_checkpoint
from ..model.inputs import InputConfig
from ..model.architecture import NetworkConfig, architecture
from ..planner import Planner, PlannerConfig
from ..window import crop_window
from .schedule import Schedule
from .train import TrainConfig, train_network
from .windows import windows_from_attempts

__all__ = ["LearnConfig", "learn", "TRAINING_SEED_OFFSET"]

TRAINING_SEED_OFFSET = 10_000_000


@dataclass(frozen=True)
class LearnConfig:
    attempts: int = 3000
    """Stop after this many stored attempts."""
    schedule: Schedule = field(default_factory=lambda: Schedule(
        random_attempts=600, boltzmann_until=2400, temperature_start=0.1, temperature_end=0.01, retrain_every=200,
        curriculum=((0, 1), (300, 3), (800, 8), (1500, 15))))
    network: NetworkConfig = field(default_factory=lambda: architecture("fast"))
    inputs: InputConfig = field(default_factory=InputConfig)
    rotations: int = 12
    mode: str = "6dof"
    """Controller mode during collection: ``6dof`` (the paper) or ``planar`` (the planar baseline)."""
    train: TrainConfig = field(default_factory=lambda: TrainConfig(learning_rate=1e-3, steps=600))
    """Faster than the paper's Adam 1e-4 for short runs: on the first 989 attempts of a run, 300 steps
    at 1e-4 gave a validation AUC of 0.45 (chance), 600 steps at 1e-3 gave 0.78."""
    object_set: str = "train"
    short_fingers: bool = False
    crop_size: int = 48
    """Stored crop around each grasp [px]; the network's window is its centre."""
    attempts_per_object: float = 2.0
    """A scene is replaced after objects * this + 3 attempts (or when the bin is empty)."""
    seed: int = 0
    noise: bool = True


class _ConstantModel:
    """Rewards 0.5 everywhere, with a real network's output geometry (before the first model)."""

    def __init__(self, card: ModelCard):
        self.card = card

    def rewards(self, batch: np.ndarray) -> np.ndarray:
        size = self.card.network.output_size(batch.shape[-1])
        return np.full((batch.shape[0], self.card.network.primitives, size, size), 0.5, dtype=np.float32)


def _newest_checkpoint(folder: Path) -> Path | None:
    candidates = sorted(p for p in (folder / "checkpoints").glob("[0-9]" * 6) if (p / "model.json").is_file())
    return candidates[-1] if candidates else None


def _make_cell(config: LearnConfig):
    from ..gripper import Gripper
    from ..sim.scene import DepthNoise, SimConfig
    from ..sim.world import SimCell

    gripper = Gripper().with_short_fingers() if config.short_fingers else Gripper()
    sim_config = SimConfig(gripper=gripper, noise=DepthNoise(enabled=config.noise))
    cell = SimCell(sim_config, config.object_set, count=0, seed=TRAINING_SEED_OFFSET)
    return cell, gripper


def learn(out: str | Path, config: LearnConfig, log=print, progress_every: int = 25) -> dict:
    """Run or resume a learning run in ``out`` (see the module docstring); returns a summary."""
    import torch

    from ..model.backend import RewardModel, TorchBackend

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    config_path = out / "config.json"
    if config_path.exists():
        # A resumed run must ask for the same settings; only the target may grow (train longer).
        previous = {k: v for k, v in json.loads(config_path.read_text()).items() if k != "attempts"}
        requested = {k: v for k, v in config_io.to_dict(config).items() if k != "attempts"}
        if previous != requested:
            different = sorted(k for k in set(previous) | set(requested) if previous.get(k) != requested.get(k))
            raise ValueError(f"{config_path}: this run was started with another configuration (differs in "
                             f"{different}); use a new --out folder or the same settings")
    config_io.save(config, config_path)
    torch.set_num_threads(max(1, torch.get_num_threads()))
    store = AttemptStore(out / "attempts.sqlite", create=True)
    cell, gripper = _make_cell(config)
    card = ModelCard(config.network, config.inputs, 320.0, config.network.receptive_field, config.rotations,
                     gripper.primitive_widths, config.mode,
                     {"command": f"binpick learn --out {out}", "object_set": config.object_set})
    network = None
    newest = _newest_checkpoint(out)
    model = _ConstantModel(card)
    if newest is not None:
        network, card = load_checkpoint(newest)
        model = RewardModel(TorchBackend(network, "cpu"), card)
        log(f"resuming from {newest} with {len(store)} attempts in the store")
    planner = Planner(model, gripper, cell.bin, PlannerConfig(mode=config.mode, grasps=1, max_candidates=150))
    schedule = config.schedule
    episode = int(store.get_meta("episode", 0))
    scene_attempts = config.attempts + 1  # forces a new scene first
    started = time.perf_counter()
    started_count = len(store)
    recent: list[int] = []
    curve_path = out / "curve.csv"
    while len(store) < config.attempts:
        count = len(store)
        objects = schedule.objects(count)
        limit = int(objects * config.attempts_per_object) + 3
        if cell.remaining() == 0 or scene_attempts >= limit:
            episode += 1
            cell.reset(TRAINING_SEED_OFFSET + config.seed * 100_000 + episode, objects)
            store.set_meta("episode", episode)
            scene_attempts = 0
            continue
        rng = np.random.default_rng([config.seed, count, episode])
        method, params = schedule.selection(count) if network is not None else ("uniform", {})
        planner.config = replace(planner.config, selection=method, **params)
        frame = cell.observe()
        result = planner.plan(frame, rng)
        scene_attempts += 1
        if not result.grasps:
            scene_attempts = limit  # nothing graspable: next scene
            continue
        grasp = result.grasps[0]
        outcome = cell.execute(GraspCommand(grasp.T_world_grasp, grasp.width, grasp.primitive))
        if outcome.unstable:
            continue
        pose = grasp.pose_plane
        spec = result.image.spec
        crop_height = crop_window(result.image.height, spec, pose.x, pose.y, pose.a, config.crop_size)
        crop_color = None if result.image.color is None else crop_window(result.image.color, spec, pose.x, pose.y,
                                                                           pose.a, config.crop_size, fill=0)
        store.add(Attempt(
            scene_id=f"{config.seed}-{episode}", scene_seed=cell.state.seed, episode=episode, step=scene_attempts,
            x=pose.x, y=pose.y, a=pose.a, primitive=grasp.primitive, z=pose.z, b=pose.b, c=pose.c,
            method=method, method_params=params, estimated_reward=grasp.reward, reward=outcome.reward,
            final_width=outcome.final_width, controller={}, timings={**result.timing_ms, "execute_ms": 1e3 * outcome.duration},
            collisions=list(outcome.collisions), mode=config.mode, object_count=objects,
            model_version=int(newest.name) if newest is not None else 0,
            crop_height=crop_height, crop_color=crop_color))
        recent = (recent + [outcome.reward])[-100:]
        done = len(store)
        if done % progress_every == 0 or done == config.attempts:
            rate = (done - started_count) / max(time.perf_counter() - started, 1e-9)
            eta = (config.attempts - done) / max(rate, 1e-9)
            temperature = f" T={params['temperature']:.3f}" if "temperature" in params else ""
            log(f"[{done:6d}/{config.attempts}] {100 * done / config.attempts:3.0f}%  {schedule.phase(done)}{temperature}"
                f"  objects {objects}  grasp rate (last {len(recent)}) {100 * np.mean(recent):5.1f}%"
                f"  {3600 * rate:.0f} attempts/h  ETA {eta / 60:.1f} min")
        if schedule.retrain_due(done) or done == config.attempts:
            windows = windows_from_attempts(store.attempts(), card.window_size, config.inputs)
            network, report = train_network(windows, config.network, replace(config.train, seed=config.train.seed + done),
                                            network, log=log)
            newest = out / "checkpoints" / f"{done:06d}"
            save_checkpoint(newest, network, replace(card, provenance={**card.provenance, "attempts": done,
                                                                        "train": report}))
            planner.model = RewardModel(TorchBackend(network, "cpu"), card)
            row = {"attempts": done, "phase": schedule.phase(done),
                   "grasp_rate_last_100": float(np.mean(recent)) if recent else math.nan,
                   "grasp_rate_since_last_model": float(np.mean([a.reward for a in store.attempts(done - schedule.retrain_every, False)]))
                   if done >= schedule.retrain_every else math.nan,
                   "validation_bce": report["validation_bce"], "validation_auc": report["validation_auc"],
                   "train_windows": report["train_windows"],
                   "train_seconds": report["seconds"], "wall_seconds": time.perf_counter() - started}
            new_file = not curve_path.exists()
            with open(curve_path, "a", newline="") as handle:
                writer = csv.DictWriter(handle, fieldnames=list(row))
                if new_file:
                    writer.writeheader()
                writer.writerow(row)
    summary = {**store.summary(), "run": str(out), "newest_checkpoint": str(newest) if newest else None}
    store.close()
    return summary
