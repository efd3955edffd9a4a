"""``binpick learn``: the self-supervised loop, resumable from what is on disk.

A run folder holds::

    config.json          the resolved LearnConfig (a resumed run must ask for the same)
    attempts.sqlite      every attempt (binpick.data.store), committed one by one
    checkpoints/NNNNNN/  the network retrained after NNNNNN attempts (safetensors + card)
    curve.csv            the learning curve: one row per retraining

Each attempt: observe the pick bin, plan with the current network and the schedule's selection
method (uniformly random grasps before the first model), execute the first accepted grasp, store
it with the orthographic crop around it.  Every ``retrain_every`` attempts the network is retrained
on all attempts so far (warm-started from the last checkpoint) and the collectors switch to it.  An
empty bin, or too many attempts on one scene, starts a new scene (the bins are refilled).
Interrupting the process loses at most the attempts in flight; the same command continues where it
stopped.

Two ways to run, the same results format:

* ``workers = 0``: this process alternates between collecting and training; the run is
  reproducible from its seed (tests, small runs).
* ``workers = N >= 1``: N collector processes play scenes and send each attempt to this process,
  the only writer to the store.  Retraining runs in its own process, on the attempts stored when
  it starts, while the collectors go on (as the paper's robot did); a collector switches to a new
  checkpoint before its next attempt once the checkpoint is complete on disk (checkpoints are
  written to a temporary folder and renamed).  When retraining takes longer than
  ``retrain_every`` attempts, the next one starts as soon as it ends, so checkpoints may be further
  apart than ``retrain_every``.  The order of attempts depends on process timing, so such a run is
  not bit-for-bit reproducible.

Scene seeds are 10,000,000 + 100,000 * seed + episode, disjoint from the benchmark seeds (below
1,000,000).
"""

from __future__ import annotations

import csv
import hashlib
import importlib.util
import json
import math
import multiprocessing
import os
import queue
import shutil
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from .. import config as config_io
from ..cell import GraspCommand
from ..data.store import Attempt, AttemptStore
from ..errors import ConfigError
from ..gripper import ANY_GRIPPER_WIDTHS, Gripper
from ..lateral import LateralConfig, LateralVariant
from ..model.architecture import NetworkConfig, architecture
from ..model.checkpoint import ModelCard, load_checkpoint, read_card, save_checkpoint
from ..model.inputs import InputConfig
from ..planner import Planner, PlannerConfig
from ..sim.randomize import CellRanges
from ..window import crop_window
from ..workspace import Bin
from .run_lock import run_lock
from .schedule import Schedule
from .train import TrainConfig, train_network
from .windows import windows_from_attempts

__all__ = ["LearnConfig", "learn", "TRAINING_SEED_OFFSET"]

TRAINING_SEED_OFFSET = 10_000_000


@dataclass(frozen=True)
class LearnConfig:
    attempts: int = 3000
    """Stop after this many stored attempts."""
    schedule: Schedule = field(
        default_factory=lambda: Schedule(
            random_attempts=600,
            boltzmann_until=2400,
            temperature_start=0.1,
            temperature_end=0.01,
            retrain_every=200,
            curriculum=((0, 1), (300, 3), (800, 8), (1500, 15)),
        )
    )
    network: NetworkConfig = field(default_factory=lambda: architecture("fast"))
    inputs: InputConfig = field(default_factory=InputConfig)
    rotations: int = 12
    mode: str = "6dof"
    """Controller mode during collection: ``6dof`` (the paper) or ``planar`` (the planar baseline)."""
    lateral: LateralConfig = field(default_factory=LateralConfig)
    """Controller settings during collection.  The controller is part of the primitive, so the model
    learns for these; they are written into every checkpoint's provenance (``controller``), where
    the planner takes them from (and warns when given other ones)."""
    train: TrainConfig = field(default_factory=lambda: TrainConfig(learning_rate=1e-3, steps=600))
    """Faster than the paper's Adam 1e-4 for short runs: on the first 989 attempts of a run, 300 steps
    at 1e-4 gave a validation AUC of 0.45 (chance), 600 steps at 1e-3 gave 0.78."""
    object_set: str = "train"
    short_fingers: bool = False
    cell: str | None = None
    """``module:function`` returning the :class:`~binpick.cell.Cell` to learn on (called once per
    collector; the cell must offer ``gripper`` and ``bin`` besides the protocol, see
    :mod:`binpick.cell`); None: the simulator.  E.g. ``binpick.remote_cell:from_env``."""
    cells: CellRanges | None = None
    """Draw a new cell (bin, camera, noise, gripper, physics) for every episode from these ranges
    (:mod:`binpick.sim.randomize`); the model then rates :data:`~binpick.gripper.ANY_GRIPPER_WIDTHS`
    and its card records the ranges.  None: every episode in the default cell."""
    crop_size: int = 48
    """Stored crop around each grasp [px]; the network's window is its centre."""
    attempts_per_object: float = 2.0
    """A scene is replaced after objects * this + 3 attempts (or when the bin is empty)."""
    seed: int = 0
    noise: bool = True
    workers: int = 0
    """Collector processes; 0 collects and trains alternately in this process (see the module docstring)."""
    training_threads: int = 0
    """Torch threads of a retraining beside collectors (0: one per core not used by a collector, at least 1)."""
    lateral_variants: tuple[LateralVariant, ...] = ()
    """Learn the lateral angles too: the model rates these variants of the controller's (b, c) per
    primitive (the first must be the model-based one, e.g. :data:`binpick.lateral.LEARNED_VARIANTS`),
    the collectors plan ``lateral_policy="learned"`` and each attempt records the variant it
    executed (``controller["lateral_variant"]``).  Empty: the model-based controller (the paper)."""
    model_based_share: float = 0.0
    """With ``lateral_variants``: the share of episodes whose collector plans with the model-based
    controller (the first variant) instead of the learned choice.  Without them the first variant's
    channel learns only from the grasps where it happened to be rated best, so the model-based
    policy a paired comparison holds against the learned one would be starved of its own attempts."""
    start_from: str | None = None
    """What a new run begins from: a finished run folder (its attempts are copied: they executed the
    model-based controller, the first variant; and its newest checkpoint), or a model-based model (a
    shipped model's name or a checkpoint folder: no attempts).  The model's output channels are
    repeated per lateral variant (:func:`binpick.model.network.with_lateral_variants`)."""
    ray: str | None = None
    """Collect with Ray actors (:mod:`binpick.learn.ray_collect`): ``local`` (a Ray instance on this
    machine) or a cluster's address; None: local processes (``workers``)."""

    def __post_init__(self) -> None:
        if self.cells is not None and self.short_fingers:
            raise ConfigError("short_fingers and cells exclude each other (cells draw the finger length)")
        if self.cell is not None and (self.cells is not None or ":" not in self.cell):
            raise ConfigError(f"cell must be 'module:function' and excludes cells, got {self.cell!r}")
        if not 0.0 <= self.model_based_share <= 1.0 or (self.model_based_share and not self.lateral_variants):
            share = self.model_based_share
            raise ConfigError(f"model_based_share must be in [0, 1] with lateral_variants, got {share}")
        primitives = len(_card_widths(self)) * max(1, len(self.lateral_variants))
        if self.network.primitives != primitives:  # one output channel per opening (and variant) the model rates
            object.__setattr__(self, "network", replace(self.network, primitives=primitives))

    def lateral_policy_for(self, episode: int) -> str:
        """The lateral policy the collectors plan ``episode`` with (drawn from the run's seed and the
        episode, so a resumed run draws the same; see :attr:`model_based_share`)."""
        if not self.lateral_variants:
            return "model-based"
        draw = np.random.default_rng([self.seed, episode, 37]).random()
        return "model-based" if draw < self.model_based_share else "learned"

    def objects(self, count: int, bin_area: float) -> int:
        """Objects in a scene after ``count`` attempts: the curriculum's, times up to 2 in a bin
        larger than the default one (the square root of the area ratio), so big bins are not sparse."""
        default_area = float(np.prod(Bin().inner_size))
        return int(round(self.schedule.objects(count) * min(max(math.sqrt(bin_area / default_area), 1.0), 2.0)))


_EXECUTION_SETTINGS = ("attempts", "workers", "training_threads", "ray")
"""Settings a resumed run may change: they say how long and on what, not what is learned."""


class _ConstantModel:
    """Rewards 0.5 everywhere, with a real network's output geometry (before the first model)."""

    def __init__(self, card: ModelCard):
        self.card = card

    def rewards(self, batch: np.ndarray) -> np.ndarray:
        """(N, M, H', W') float32 0.5 for a batch (N, C, H, W) of any image size."""
        rows, cols = (self.card.network.output_size(side) for side in batch.shape[-2:])
        return np.full((batch.shape[0], self.card.network.primitives, rows, cols), 0.5, dtype=np.float32)


def newest_checkpoint(run: Path) -> Path | None:
    """The complete checkpoint folder of ``run`` trained on the most attempts (None before the first)."""
    candidates = sorted(p for p in (Path(run) / "checkpoints").glob("[0-9]" * 6) if (p / "model.json").is_file())
    return candidates[-1] if candidates else None


def _gripper(config: LearnConfig) -> Gripper:
    return Gripper().with_short_fingers() if config.short_fingers else Gripper()


def _card_widths(config: LearnConfig) -> tuple[float, ...]:
    """The openings the model rates: every common one for randomized or users' cells (a gripper
    plans with those it can open), else the default gripper's."""
    if config.cells is not None or config.cell is not None:
        return ANY_GRIPPER_WIDTHS
    return _gripper(config).primitive_widths


def _initial_card(config: LearnConfig, out: Path) -> ModelCard:
    return replace(_model_based_card(config, out), network=config.network, lateral_variants=config.lateral_variants)


def _model_based_card(config: LearnConfig, out: Path) -> ModelCard:
    """The card of ``config`` without lateral variants (what a ``start_from`` run's model had)."""
    primitives = len(_card_widths(config))
    return ModelCard(
        replace(config.network, primitives=primitives),
        config.inputs,
        320.0,
        config.network.receptive_field,
        config.rotations,
        _card_widths(config),
        config.mode,
        {
            "command": f"binpick learn --out {out}",
            "object_set": config.object_set,
            "controller": config_io.to_dict(config.lateral),
            **({"cells": config_io.to_dict(config.cells)} if config.cells is not None else {}),
        },
    )


def _cell_factory(spec: str) -> Callable[[], object]:
    """The function named by ``module:function`` (``LearnConfig.cell``)."""
    module_name, _, function = spec.partition(":")
    try:
        factory = getattr(importlib.import_module(module_name), function)
    except (ImportError, AttributeError) as error:
        raise ConfigError(f"cell {spec!r}: cannot import it ({error})") from None
    if not callable(factory):
        raise ConfigError(f"cell {spec!r} is not a function")
    return factory


def _scene_seed(config: LearnConfig, episode: int) -> int:
    """The seed of a training scene (see the module docstring), which the loop gives the cell."""
    return TRAINING_SEED_OFFSET + config.seed * 100_000 + episode


def _objects_left(cell) -> bool:
    """Whether the pick bin still holds something (True where the cell cannot tell)."""
    remaining = cell.remaining() if hasattr(cell, "remaining") else None
    return remaining is None or remaining > 0


def _simulated_cell(config: LearnConfig):
    from ..sim.scene import DepthNoise, SimConfig
    from ..sim.world import SimCell

    sim_config = SimConfig(gripper=_gripper(config), noise=DepthNoise(enabled=config.noise))
    return SimCell(sim_config, config.object_set, count=0, seed=TRAINING_SEED_OFFSET)


class _Collector:
    """One cell with its planner: plays training scenes and yields their attempts.

    The cell is the simulator's (one per episode with randomized ``cells``), or what
    ``make_cell()`` (or ``config.cell``) returns: any :class:`~binpick.cell.Cell` with ``gripper``
    and ``bin``; the loop gives it each scene's seed.
    """

    def __init__(self, config: LearnConfig, out: Path, threads: int | None = None, make_cell=None):
        self.config = config
        self.out = out
        self.threads = threads
        """Inference threads (None: the runtime's default)."""
        if make_cell is None and config.cell is not None:
            make_cell = _cell_factory(config.cell)
        self.own_cell = make_cell is not None
        """Whether the cell is the user's (else the simulator's)."""
        self.cell = make_cell() if self.own_cell else _simulated_cell(config)
        gripper = self.cell.gripper
        self.version = 0
        """Attempts the checkpoint in use was trained on (0 also for a ``start_from`` model's)."""
        self.loaded = False
        """Whether a checkpoint is in use; before the first, grasps are uniform random."""
        self.planner = Planner(
            _ConstantModel(_initial_card(config, out)),
            gripper,
            self.cell.bin,
            PlannerConfig(
                mode=config.mode,
                grasps=1,
                max_candidates=150,
                lateral=config.lateral,
                lateral_policy=config.lateral_policy_for(0),
            ),
        )

    def refresh_model(self) -> None:
        """Switch to the newest complete checkpoint of the run, if it is not the one in use.

        ONNX Runtime when the checkpoint has ``model.onnx`` (measured: inference was 268 ms of a
        300 ms plan with torch on one thread beside the simulator), else torch.
        """
        from ..model.backend import load_model

        newest = newest_checkpoint(self.out)
        if newest is None or (self.loaded and int(newest.name) == self.version):
            return
        self.planner.model = load_model(newest, "auto", "cpu", threads=self.threads)
        self.version, self.loaded = int(newest.name), True

    def _new_scene(self, episode: int, count: int) -> int:
        """Fill the bin for ``episode`` (in a new cell when ``cells`` are randomized); returns the
        number of objects dropped into it."""
        config = self.config
        seed = _scene_seed(config, episode)
        if config.cells is None:
            objects = config.objects(count, float(np.prod(self.cell.bin.inner_size)))
            try:
                self.cell.reset(seed, objects)
            except TypeError:  # a cell that cannot choose the object count
                self.cell.reset(seed)
            return objects
        from ..sim.world import SimCell

        cell_config = config.cells.draw(np.random.default_rng([config.seed, episode, 31]))
        objects = config.objects(count, float(np.prod(cell_config.bin.inner_size)))
        self.cell.camera.close()
        self.cell = SimCell(cell_config, config.object_set, count=objects, seed=seed)
        settings = replace(self.planner.config, lateral_policy=config.lateral_policy_for(episode))
        self.planner = Planner(self.planner.model, cell_config.gripper, self.cell.bin, settings)
        return objects

    def _use_lateral_policy(self, policy: str) -> None:
        """Plan with ``policy`` (a new planner: its reward channels are chosen when it is made)."""
        planner = self.planner
        if planner.config.lateral_policy != policy:
            config = replace(planner.config, lateral_policy=policy)
            self.planner = Planner(planner.model, planner.gripper, planner.bin, config)

    def play_scene(self, episode: int, count: int) -> Iterator[Attempt]:
        """Fill the bin for ``episode`` and yield its attempts until it is empty or its attempt limit is reached.

        ``count`` is the number of attempts stored before this scene; the schedule's exploration
        method and temperature follow it as the scene's attempts are yielded.
        """
        config, schedule = self.config, self.config.schedule
        objects = self._new_scene(episode, count)
        self._use_lateral_policy(config.lateral_policy_for(episode))  # a no-op where _new_scene made the planner
        limit = int(objects * config.attempts_per_object) + 3
        step = 0
        while step < limit and _objects_left(self.cell):
            self.refresh_model()
            rng = np.random.default_rng([config.seed, count, episode])
            method, params = schedule.selection(count) if self.loaded else ("uniform", {})
            self.planner.config = replace(self.planner.config, selection=method, **params)
            result = self.planner.plan(self.cell.observe(), rng)
            step += 1
            if not result.grasps:
                return  # nothing graspable: next scene
            grasp = result.grasps[0]
            outcome = self.cell.execute(GraspCommand(grasp.T_world_grasp, grasp.width, grasp.primitive))
            if outcome.unstable:
                continue  # the scene was rebuilt; nothing to learn from this attempt
            pose, spec = grasp.pose_plane, result.image.spec
            crop_height = crop_window(result.image.height, spec, pose.x, pose.y, pose.a, config.crop_size)
            crop_color = (
                None
                if result.image.color is None
                else crop_window(result.image.color, spec, pose.x, pose.y, pose.a, config.crop_size, fill=0)
            )
            yield Attempt(
                scene_id=f"{config.seed}-{episode}",
                scene_seed=_scene_seed(config, episode),
                episode=episode,
                step=step,
                x=pose.x,
                y=pose.y,
                a=pose.a,
                primitive=grasp.primitive,
                z=pose.z,
                b=pose.b,
                c=pose.c,
                method=method,
                method_params=params,
                estimated_reward=grasp.reward,
                reward=outcome.reward,
                final_width=outcome.final_width,
                controller={"lateral_variant": grasp.lateral_variant} if config.lateral_variants else {},
                timings={**result.timing_ms, "execute_ms": 1e3 * outcome.duration},
                collisions=list(outcome.collisions),
                mode=config.mode,
                object_count=objects,
                model_version=self.version,
                crop_height=crop_height,
                crop_color=crop_color,
            )
            count += 1


def _exit_with_parent(interval: float = 0.5) -> None:
    """End this worker process within ``interval`` [s] of its parent's death, whatever it is doing
    (training, or blocked on a full result pipe that nobody reads any more)."""
    parent = multiprocessing.parent_process()
    if parent is None:
        return

    def watch() -> None:
        while parent.is_alive():
            time.sleep(interval)
        os._exit(3)

    threading.Thread(target=watch, daemon=True, name="binpick-parent-watch").start()


def _collector_process(config: LearnConfig, out: Path, tasks, results) -> None:
    """A collector worker: plays the scenes it is sent ((episode, count) or None to stop)."""
    import torch

    _exit_with_parent()

    torch.set_num_threads(1)
    parent = multiprocessing.parent_process()
    collector = _Collector(config, out, threads=1)
    while True:
        try:
            task = tasks.get(timeout=1.0)
        except queue.Empty:
            if parent is not None and not parent.is_alive():
                return  # the writer is gone (killed): stop rather than collect into nothing
            continue
        if task is None:
            return
        episode, count = task
        for attempt in collector.play_scene(episode, count):
            results.put(("attempt", attempt))
            if parent is not None and not parent.is_alive():
                return
        results.put(("scene_done", episode))


def retrain(out: Path, config: LearnConfig, attempts: int, threads: int = 0, log=None) -> Path:
    """Train on the first ``attempts`` stored attempts, warm-started from the newest checkpoint.

    Writes ``checkpoints/{attempts:06d}`` (via a temporary folder, renamed when complete) with the
    training report in its card's provenance; returns the folder.
    """
    import torch

    if threads:
        torch.set_num_threads(threads)
    previous = newest_checkpoint(out)
    network, card = load_checkpoint(previous) if previous is not None else (None, _initial_card(config, out))
    with AttemptStore(out / "attempts.sqlite", readonly=True) as store:
        stored = store.attempts(end=attempts)
    windows = windows_from_attempts(stored, card.window_size, config.inputs, card.lateral_variants)
    network, report = train_network(
        windows, config.network, replace(config.train, seed=config.train.seed + attempts), network, log=log
    )
    folder = out / "checkpoints" / f"{attempts:06d}"
    partial = out / "checkpoints" / f".partial-{attempts:06d}-{os.getpid()}"
    shutil.rmtree(partial, ignore_errors=True)
    card = replace(card, provenance={**card.provenance, "attempts": attempts, "train": report})
    save_checkpoint(partial, network, card)
    from ..model.backend import write_onnx

    write_onnx(network, card, partial)
    shutil.rmtree(folder, ignore_errors=True)
    os.replace(partial, folder)
    return folder


def _retrain_process(out: Path, config: LearnConfig, attempts: int, threads: int) -> None:
    _exit_with_parent()
    retrain(out, config, attempts, threads)


class _Run:
    """The writer's side of a run: the store, progress lines and the learning curve."""

    def __init__(self, out: Path, config: LearnConfig, log: Callable[[str], None], progress_every: int):
        self.out, self.config, self.log, self.progress_every = out, config, log, progress_every
        self.store = AttemptStore(out / "attempts.sqlite", create=True)
        self.recent: list[int] = []
        self.restart_clock()

    def restart_clock(self) -> None:
        """Measure the collection rate from now on (attempts copied or stored before do not count)."""
        self.started = time.perf_counter()
        self.started_count = len(self.store)

    def record(self, attempt: Attempt) -> int:
        """Store one attempt and print a progress line when due; returns the stored count."""
        self.store.add(attempt)
        self.recent = (self.recent + [attempt.reward])[-100:]
        done = len(self.store)
        if done % self.progress_every == 0 or done == self.config.attempts:
            rate = (done - self.started_count) / max(time.perf_counter() - self.started, 1e-9)
            eta = (self.config.attempts - done) / max(rate, 1e-9)
            params = attempt.method_params
            temperature = f" T={params['temperature']:.3f}" if "temperature" in params else ""
            self.log(
                f"[{done:6d}/{self.config.attempts}] {100 * done / self.config.attempts:3.0f}%  "
                f"{self.config.schedule.phase(done)}{temperature}  objects {attempt.object_count}  "
                f"grasp rate (last {len(self.recent)}) {100 * np.mean(self.recent):5.1f}%  "
                f"model {attempt.model_version}  {3600 * rate:.0f} attempts/h  ETA {eta / 60:.1f} min"
            )
        return done

    def add_curve_row(self, checkpoint: Path) -> None:
        """Append the learning-curve row of a finished retraining (curve.csv)."""
        card = read_card(checkpoint)
        attempts, report = int(card.provenance["attempts"]), card.provenance["train"]
        rewards = [a.reward for a in self.store.attempts(0, False, end=attempts)]
        since = rewards[-self.config.schedule.retrain_every :]
        row = {
            "attempts": attempts,
            "phase": self.config.schedule.phase(attempts),
            "grasp_rate_last_100": float(np.mean(rewards[-100:])) if rewards else math.nan,
            "grasp_rate_since_last_model": float(np.mean(since)) if since else math.nan,
            "validation_bce": report["validation_bce"],
            "validation_auc": report["validation_auc"],
            "train_windows": report["train_windows"],
            "train_seconds": report["seconds"],
            "wall_seconds": time.perf_counter() - self.started,
        }
        path = self.out / "curve.csv"
        new_file = not path.exists()
        with open(path, "a", newline="") as handle:
            writer = csv.DictWriter(handle, fieldnames=list(row))
            if new_file:
                writer.writeheader()
            writer.writerow(row)
        self.log(
            f"model {attempts:06d}: validation BCE {report['validation_bce']:.4f}, "
            f"AUC {report['validation_auc']:.3f}, trained {report['seconds']:.0f} s"
        )

    def next_episode(self) -> int:
        episode = int(self.store.get_meta("episode", 0)) + 1
        self.store.set_meta("episode", episode)
        return episode


def _differences(previous: LearnConfig, requested: LearnConfig) -> list[str]:
    """The settings in which two configurations differ, except how long and on how many processes."""
    old, new = (
        {k: v for k, v in config_io.to_dict(c).items() if k not in _EXECUTION_SETTINGS} for c in (previous, requested)
    )
    return sorted(k for k in set(old) | set(new) if old.get(k) != new.get(k))


def _check_resume(config_path: Path, config: LearnConfig) -> None:
    """A resumed run must ask for the same settings (except how long and on how many processes).

    The run's settings are read back through :class:`LearnConfig`, so a field added to the library
    since the run started counts with its default (which is what the run used: defaults keep the
    old behaviour), not as a difference.
    """
    if not config_path.exists():
        return
    different = _differences(config_io.load(LearnConfig, config_path), config)
    if different:
        raise ConfigError(
            f"{config_path}: this run was started with another configuration (differs in "
            f"{different}); use a new --out folder or the same settings (to resume it as it was "
            f"started: --config {config_path})"
        )


def _check_store_config(store: AttemptStore, config: LearnConfig, out: Path) -> None:
    """The store records the resolved configuration it was collected with (and its SHA-256); a
    resume must ask for the same, even when ``config.json`` was deleted or replaced."""
    recorded = store.get_meta("config")
    if recorded is not None:
        different = _differences(config_io.from_dict(LearnConfig, recorded, f"{out}/attempts.sqlite"), config)
        if different:
            raise ConfigError(
                f"{out / 'attempts.sqlite'}: its attempts were collected with another configuration (differs in "
                f"{different}); use a new --out folder or the settings recorded in the store "
                "(binpick validate --json shows them)"
            )
    resolved = config_io.to_dict(config)
    store.set_meta("config", resolved)
    store.set_meta("config_sha256", hashlib.sha256(json.dumps(resolved, sort_keys=True).encode()).hexdigest())


def _start_from(run: _Run, source: str) -> None:
    """Begin ``run`` from ``source`` (see :attr:`LearnConfig.start_from`): copy a run folder's
    attempts up to its newest checkpoint, and write that checkpoint, or a model's, grown to the
    run's lateral variants, as the run's first."""
    from ..model.backend import write_onnx
    from ..model.network import with_lateral_variants
    from ..pretrained import SHIPPED

    checkpoint, attempts = _start_point(source)
    network, card = load_checkpoint(checkpoint)
    expected = _model_based_card(run.config, run.out)
    if (
        card.lateral_variants
        or card.network.layers != expected.network.layers
        or card.inputs != expected.inputs
        or card.primitive_widths != expected.primitive_widths
    ):
        raise ConfigError(
            f"start_from {checkpoint}: its model is not a model-based one of this run's network, inputs and openings"
        )
    for attempt in attempts:
        run.store.add(replace(attempt, id=None))
    run.log(f"started from {checkpoint}: {len(attempts)} attempts copied")
    run.restart_clock()
    grown = with_lateral_variants(network, max(1, len(run.config.lateral_variants)))
    card = _initial_card(run.config, run.out)
    started_from = source if source in SHIPPED else str(checkpoint)  # a shipped model by its name, not its path
    card = replace(card, provenance={**card.provenance, "started_from": started_from})
    folder = run.out / "checkpoints" / f"{len(attempts):06d}"
    save_checkpoint(folder, grown, card)
    write_onnx(grown, card, folder)


def _start_point(source: str) -> tuple[Path, list]:
    """The checkpoint folder a run begins from and the attempts it was trained on (none for a model)."""
    from ..pretrained import model_folder

    folder = Path(source)
    if (folder / "attempts.sqlite").is_file():
        checkpoint = newest_checkpoint(folder)
        if checkpoint is None:
            raise ConfigError(f"start_from {folder}: a run folder without a checkpoint")
        with AttemptStore(folder / "attempts.sqlite", readonly=True) as store:
            return checkpoint, store.attempts(end=int(checkpoint.name))
    checkpoint = model_folder(source)
    if not (checkpoint / "model.json").is_file():
        raise ConfigError(
            f"start_from {source}: neither a run folder with attempts nor a model (shipped name or checkpoint)"
        )
    return checkpoint, []


def _retrain_if_due(run: _Run) -> None:
    """A run stopped during a retraining resumes by doing it: the attempts stored since the newest
    checkpoint include one at which a retraining was due (else the next attempts would be
    collected with the older model, silently)."""
    stored, schedule = len(run.store), run.config.schedule
    newest = newest_checkpoint(run.out)
    trained = int(newest.name) if newest is not None else 0
    if stored < run.config.attempts and any(schedule.retrain_due(n) for n in range(trained + 1, stored + 1)):
        run.log(f"a retraining was due at {stored} attempts and had not finished: retraining first")
        run.add_curve_row(retrain(run.out, run.config, stored, log=run.log))


def learn(out: str | Path, config: LearnConfig, log=print, progress_every: int = 25, make_cell=None) -> dict:
    """Run or resume a learning run in ``out`` (see the module docstring); returns a summary.

    ``make_cell``: a function returning the :class:`~binpick.cell.Cell` to learn on (with ``gripper``
    and ``bin``), instead of the simulator or ``config.cell``; only with ``workers = 0`` (collector
    processes import ``config.cell`` themselves).
    """
    if config.workers < 0:
        raise ConfigError("workers must be >= 0")
    if make_cell is not None and (config.workers or config.ray is not None):
        raise ConfigError("make_cell needs workers = 0; for collector processes give config.cell = 'module:function'")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    with run_lock(out, log):
        return _learn_locked(out, config, log, progress_every, make_cell)


def _learn_locked(out: Path, config: LearnConfig, log, progress_every: int, make_cell=None) -> dict:
    _check_resume(out / "config.json", config)
    run = _Run(out, config, log, progress_every)
    try:
        _check_store_config(run.store, config, out)
        config_io.save(config, out / "config.json")
        if config.start_from is not None and not len(run.store):
            _start_from(run, config.start_from)
        if len(run.store) and newest_checkpoint(out) is not None:
            log(f"resuming from {newest_checkpoint(out)} with {len(run.store)} attempts in the store")
        _retrain_if_due(run)
        if config.ray is not None:
            from .ray_collect import learn_on_ray

            learn_on_ray(run, config.ray)
        elif config.workers == 0:
            _learn_alternating(run, make_cell)
        else:
            _learn_parallel(run)
        newest = newest_checkpoint(out)
        if len(run.store) and (newest is None or int(newest.name) < len(run.store)):
            run.add_curve_row(retrain(out, config, len(run.store), log=log))  # the final model sees every attempt
        newest = newest_checkpoint(out)
        return {**run.store.summary(), "run": str(out), "newest_checkpoint": str(newest) if newest else None}
    finally:
        run.store.close()


def _learn_alternating(run: _Run, make_cell=None) -> None:
    config, schedule = run.config, run.config.schedule
    collector = _Collector(config, run.out, make_cell=make_cell)
    while len(run.store) < config.attempts:
        for attempt in collector.play_scene(run.next_episode(), len(run.store)):
            done = run.record(attempt)
            if schedule.retrain_due(done) and done < config.attempts:
                run.add_curve_row(retrain(run.out, config, done, log=run.log))
            if done >= config.attempts:
                break


def _learn_parallel(run: _Run) -> None:
    supervisor = _Supervisor(run)
    supervisor.start_collectors()
    try:
        while len(run.store) < run.config.attempts:
            supervisor.collect_trainer()
            supervisor.maybe_retrain()
            supervisor.take_result()
        supervisor.finish_training()
    finally:
        supervisor.stop()


class _Supervisor:
    """The main process of a parallel run: collectors send attempts, it alone writes them, and a
    retraining process runs beside them every ``retrain_every`` attempts."""

    def __init__(self, run: _Run):
        self.run = run
        self.context = multiprocessing.get_context("spawn")  # fork would copy torch's and MuJoCo's threads and GL state
        self.tasks, self.results = self.context.Queue(), self.context.Queue()
        config = run.config
        self.threads = config.training_threads or max(1, (os.cpu_count() or 1) - config.workers)
        self.workers = [
            self.context.Process(
                target=_collector_process,
                args=(config, run.out, self.tasks, self.results),
                daemon=True,
                name=f"binpick-collector-{i}",
            )
            for i in range(config.workers)
        ]
        self.trainer = None
        newest = newest_checkpoint(run.out)
        self.last_trained = int(newest.name) if newest is not None else 0

    def start_collectors(self) -> None:
        for worker in self.workers:
            worker.start()
        for _ in self.workers:
            self.tasks.put((self.run.next_episode(), len(self.run.store)))

    def collect_trainer(self) -> None:
        """A finished retraining adds its curve row; a failed one stops the run."""
        if self.trainer is None or self.trainer.is_alive():
            return
        if self.trainer.exitcode != 0:
            raise RuntimeError(f"retraining failed (exit code {self.trainer.exitcode}); see the messages above")
        self.run.add_curve_row(newest_checkpoint(self.run.out))
        self.trainer = None

    def maybe_retrain(self) -> None:
        done, config = len(self.run.store), self.run.config
        if (
            self.trainer is None
            and done - self.last_trained >= config.schedule.retrain_every
            and done < config.attempts
        ):
            self.trainer = self.context.Process(
                target=_retrain_process,
                args=(self.run.out, config, done, self.threads),
                daemon=True,
                name="binpick-trainer",
            )
            self.trainer.start()
            self.last_trained = done

    def take_result(self) -> None:
        """Record the next attempt, or give a collector that finished its scene the next one."""
        try:
            kind, payload = self.results.get(timeout=1.0)
        except queue.Empty:
            dead = [w.name for w in self.workers if not w.is_alive()]
            if dead:
                raise RuntimeError(
                    f"collector process(es) {dead} stopped unexpectedly; see the messages above"
                ) from None
            return
        if kind == "attempt":
            self.run.record(payload)
        else:
            self.tasks.put((self.run.next_episode(), len(self.run.store)))

    def finish_training(self) -> None:
        if self.trainer is not None:
            self.trainer.join()
            if self.trainer.exitcode == 0:
                self.run.add_curve_row(newest_checkpoint(self.run.out))

    def stop(self) -> None:
        for worker in self.workers:
            worker.terminate()
        for worker in self.workers:
            worker.join(timeout=5)
        if self.trainer is not None and self.trainer.is_alive():
            self.trainer.terminate()
