"""The settings of a learning run (:class:`LearnConfig`), written out as the run's ``config.json``.

Scene seeds are 10,000,000 + 100,000 * seed + episode (:func:`scene_seed`), disjoint from the
benchmark seeds (below 1,000,000).  The simulator's settings (object set, short fingers, noise,
randomized cell ranges) are data here: the caller turns them into a cell source
(:func:`simulator_settings`), so the loop never imports the simulator.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from ..cell.ranges import CellRanges
from ..errors import ConfigError
from ..gripper import ANY_GRIPPER_WIDTHS, Gripper
from ..lateral import LateralConfig, LateralVariant
from ..model.architecture import NetworkConfig, architecture
from ..model.inputs import InputConfig
from ..workspace import Bin
from .schedule import Schedule
from .train import TrainConfig

__all__ = [
    "LearnConfig",
    "TRAINING_SEED_OFFSET",
    "EXECUTION_SETTINGS",
    "scene_seed",
    "home_gripper",
    "card_widths",
    "simulator_settings",
]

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
    :mod:`binpick.cell`); None: the simulator.  E.g. ``binpick.cell.remote:from_env``."""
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
    repeated per lateral variant (:func:`binpick.model.network.with_lateral_variants`); a model of
    other openings (a one-cell model beginning a run over randomized cells) starts each of the
    run's openings from its nearest (:func:`binpick.model.network.with_openings`; a run folder of
    other openings is refused: its attempts' primitives mean those)."""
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
        primitives = len(card_widths(self)) * max(1, len(self.lateral_variants))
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


EXECUTION_SETTINGS = ("attempts", "workers", "training_threads", "ray")
"""Settings a resumed run may change: they say how long and on what, not what is learned."""


def scene_seed(config: LearnConfig, episode: int) -> int:
    """The seed of a training scene (see the module docstring), which the loop gives the cell."""
    return TRAINING_SEED_OFFSET + config.seed * 100_000 + episode


def home_gripper(config: LearnConfig) -> Gripper:
    """The gripper of the simulator's home cell for this run."""
    return Gripper().with_short_fingers() if config.short_fingers else Gripper()


def card_widths(config: LearnConfig) -> tuple[float, ...]:
    """The openings the model rates: every common one for randomized or users' cells (a gripper
    plans with those it can open), else the home gripper's."""
    if config.cells is not None or config.cell is not None:
        return ANY_GRIPPER_WIDTHS
    return home_gripper(config).primitive_widths


def simulator_settings(config: LearnConfig) -> dict:
    """The keyword arguments of :class:`binpick.sim.cell_source.SimCellSource` for this run (the
    simulator's own settings are data here; the caller, e.g. the CLI, builds the source)."""
    return {
        "object_set": config.object_set,
        "gripper": home_gripper(config),
        "noise": config.noise,
        "ranges": config.cells,
        "run_seed": config.seed,
    }
