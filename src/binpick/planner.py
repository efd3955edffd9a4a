"""The planner: RGBD frame + camera model (+ bin) -> ranked, adapted, collision-checked 6-DoF grasps.

This is the library's front door (paper Sec. III-B to III-D)::

    frame -> orthographic image of the bin floor (outside of the bin painted as wall)
          -> N pre-rotated images -> psi -> rewards over (rotation, primitive, row, column)
          -> candidates in selection order -> C_bc: z, b, c and the checks (rejection sampling)
          -> the first ``grasps`` accepted, with their poses in the world and camera frames.

When no candidate passes every check, no grasp is returned and the rejection counts say why.  A
caller that would rather try a poor grasp than none asks for ``fallback=True``: then, when some
candidates were rejected only as ``too_shallow`` (a finger lands on something before the
fingertips are deep enough; see :mod:`binpick.lateral`), the best of those come back marked
``relaxed = "too_shallow"`` (they fail often: on another cell 24 of 50 failed grasps were such).

The gripper plans with the model's openings that its stroke allows (the first ones: they are sorted);
a gripper that can open none of them is refused.

With a camera that is not square to the bin floor (the planning bin from
:meth:`binpick.workspace.Bin.facing_camera`, whose ``floor_plane`` is tilted against the image
plane), the network is shown the heights above that floor by default (``network_heights``), the
controller the heights above the image plane: the network was trained on a level floor, and a
ramp under every object is something it has never seen; the lateral controller is what brings the
grasp square to the real floor.  A level floor leaves the network's input unchanged.

Two options beyond the paper, off by default (measured on development scenes, neither helped the
shipped model; see the README): ``smoothing`` orders candidates by a blurred reward map, ``refine``
re-rates the first candidates between the network's output cells before the controller sees them.

Modes (a setting, not a fork): ``6dof`` (the paper's method; with a planar-trained network this is
the paper's "Planar + Model"), ``planar`` (b = c = 0).  A frame in which nothing can be grasped
returns an empty list and the rejection counts, never a traceback.
"""

from __future__ import annotations

import dataclasses
import math
import time
import warnings
from collections import Counter
from dataclasses import dataclass, replace

import cv2
import numpy as np

from .coverage import camera_outside_training, outside_training
from .errors import ConfigError, FrameError
from .frame import RGBDFrame
from .geometry import Pose, invert_transform
from .gripper import Gripper
from .lateral import ControllerMode, LateralConfig, LateralController, Rejection
from .lateral.config import LATERAL_POLICIES
from .model.checkpoint import CheckpointMismatch
from .model.inputs import network_input
from .model.selection import near_any, select
from .model.sparse import head_layers, rate_candidates
from .ortho import OrthoImage, OrthoSpec, render_depth
from .window import PlanarGrid, crop_window, default_angles, rotate_stack
from .workspace import Bin

__all__ = ["PlannerConfig", "Planner", "PlannedGrasp", "PlanResult", "raised_cells", "plan_report"]


_FALLBACK_CANDIDATES = 4
"""Per grasp asked for, how many too-shallow candidates are kept for the fallback (some of them
fail the collision checks when adapted again)."""


@dataclass(frozen=True)
class PlannerConfig:
    """Settings of the planner (the network's own settings come from its model card)."""

    mode: str = "6dof"
    """``6dof`` or ``planar`` (see the module docstring)."""
    selection: str = "greedy"
    """A method of :mod:`binpick.model.selection`."""
    temperature: float = 0.1
    epsilon: float = 0.1
    top_k: int = 5
    grasps: int = 5
    """How many accepted grasps to return (ranked)."""
    max_candidates: int = 2000
    """How many candidates the controller may examine before giving up.  In dense clutter most of
    the top-rated ones are rejected (mostly ``too_shallow``); 300 left scenes without a grasp."""
    nms_radius: float = 0.01
    """Returned grasps are at least this far apart [m] (0 disables)."""
    spread: float = 0.05
    """With more than one grasp asked for, each returned grasp lies at least this far [m] from the
    better ones, where the candidates allow: the ranked list offers other objects or regions, not
    five variants of one grasp.  Candidates set aside for it fill the list if too few are that far
    apart.  0: only ``nms_radius`` (as before 0.2.0).  One grasp asked for: no effect."""
    avoid_radius: float = 0.015
    """Candidates centred within this distance [m] of a point passed as ``plan(avoid=...)`` (where
    grasps just failed) are skipped."""
    margin: float = 0.02
    """Border around the bin's inner floor in the orthographic image [m]."""
    image_size: int | None = None
    """Side of the rotated images [px]; None: large enough for every grasp centre inside the bin."""
    min_centre_height: float | None = 0.004
    """Candidates are centred on something at least this high above the floor [m] (None: anywhere
    over the bin, as in the paper).  Training and inference use the same rule: the network never
    learns about grasps centred on the bare floor, so it must not be asked about them.  "Something"
    is a measured cell this high with at least two of its four neighbours this high too
    (:func:`raised_cells`): a lone cell or a pair is depth noise (on a tilted bare table it reached
    4.8 mm), while the edge, corner or one-cell-wide ridge of an object still counts."""
    network_heights: str = "above_floor"
    """What the network's height channel measures: ``above_floor`` (the bin's ``floor_plane``) or
    ``above_plane`` (the image plane, as in the paper).  The two differ only when the floor is tilted
    against the image plane (a tilted camera, see the module docstring)."""
    smoothing: float = 0.0
    """Standard deviation [m] of a Gaussian blur of each reward map (per rotation and primitive,
    over the plane) before candidates are ordered (0: none, as in the paper).  A blurred map
    prefers grasps whose neighbours are rated well too, i.e. that tolerate a few millimetres of
    error (GG-CNN filters its quality map so).  Returned grasps keep their cell's own reward."""
    refine: int = 0
    """How many of the first candidates (in selection order) are refined below the network's grid
    before the controller sees them (0: none, as in the paper).  Each is re-rated at 27 planar poses
    around its output cell (half an output stride either way along both grasp axes, half the angle
    step either way) by running the network on those windows, and moves to the best; the refined
    ones are then re-ranked by their new rewards.  Costs about 1.2 ms per candidate on 2 CPU cores."""
    fallback: bool = False
    """Return too-shallow candidates, marked ``relaxed``, when nothing passes every check (see the
    module docstring); off: such a frame returns no grasp."""
    rate_candidates_only: bool = True
    """The network rates, per rotation, only the bounding box of the output cells that can be
    candidates (centre over the bin and raised, fingertips inside); the rest of
    ``PlanResult.rewards`` reads 0.  False (or ``smoothing``): every cell, as the paper does.  The
    rewards of candidate cells are the same either way (a fully convolutional network)."""
    lateral: LateralConfig | None = None
    """Controller settings; None: those the model was trained with (its card's
    ``provenance["controller"]``), or the defaults for a card that does not say."""
    lateral_policy: str = "model-based"
    """How b and c are chosen: ``model-based`` (the controller, the paper's method) or ``learned``
    (a model that rates lateral variants, :attr:`ModelCard.lateral_variants`: each planar grasp
    takes the variant the network rates best, clipped into the collision-free intervals as the
    controller's own angles are).  A learned-lateral model planned ``model-based`` uses only its
    first variant, the controller's."""
    lateral_margin: float = 0.0
    """With ``lateral_policy="learned"``: how much higher than the model-based variant's an other
    variant must be rated to be taken, in reward (the order of candidates subtracts it from every
    other variant's rating; returned grasps keep their own rewards).  0: the best-rated variant."""

    def __post_init__(self) -> None:
        ControllerMode(self.mode)
        if self.network_heights not in ("above_floor", "above_plane"):
            raise ConfigError(f"network_heights must be above_floor or above_plane, got {self.network_heights!r}")
        if self.grasps < 1 or self.max_candidates < 1:
            raise ConfigError("grasps and max_candidates must be at least 1")
        if not self.smoothing >= 0:
            raise ConfigError(f"smoothing must be at least 0 m, got {self.smoothing}")
        if self.refine < 0:
            raise ConfigError(f"refine must be at least 0, got {self.refine}")
        if not self.spread >= 0:
            raise ConfigError(f"spread must be at least 0 m, got {self.spread}")
        if not 0 <= self.lateral_margin <= 1:
            raise ConfigError(f"lateral_margin must lie in [0, 1], got {self.lateral_margin}")
        if self.lateral_policy not in LATERAL_POLICIES:
            raise ConfigError(
                f"lateral_policy must be one of {', '.join(LATERAL_POLICIES)}, got {self.lateral_policy!r}"
            )


@dataclass(frozen=True)
class PlannedGrasp:
    """One accepted grasp.

    ``pose_world`` / ``pose_camera``: (x, y, z, a, b, c) of the grasp frame (TCP between the
    fingertips, jaws along x, approach along -z) in the world and camera frames;
    ``T_world_grasp`` / ``T_cam_grasp`` the same as 4x4 matrices; ``pose_plane`` in the
    orthographic image's plane frame, where a, b, c are the paper's angles.
    """

    rank: int
    reward: float
    primitive: int
    width: float
    pose_plane: Pose
    pose_world: Pose
    pose_camera: Pose
    T_world_grasp: np.ndarray
    T_cam_grasp: np.ndarray
    index: tuple[int, int, int, int]
    """(rotation, primitive, row, column) of the network output."""
    relaxed: str | None = None
    """None: the grasp passed every check; ``"too_shallow"``: it did not (a fallback, see the module
    docstring)."""
    collision_free: bool = True
    """False only in planar mode, where the collision model's verdict is reported, not enforced
    (``LateralConfig.reject_planar_collisions``): the upright gripper would touch something."""
    lateral_variant: str = "model"
    """The lateral choice b and c came from: ``model`` (the model-based controller), or the name of
    the learned-lateral model's variant (:data:`binpick.lateral.LEARNED_VARIANTS`)."""

    def to_dict(self) -> dict:
        return {
            "rank": self.rank,
            "reward": self.reward,
            "primitive": self.primitive,
            "width": self.width,
            "relaxed": self.relaxed,
            "collision_free": self.collision_free,
            "lateral_variant": self.lateral_variant,
            "pose_plane": self.pose_plane.to_dict(),
            "pose_world": self.pose_world.to_dict(),
            "pose_camera": self.pose_camera.to_dict(),
            "T_world_grasp": self.T_world_grasp.tolist(),
            "T_cam_grasp": self.T_cam_grasp.tolist(),
            "index": list(self.index),
        }


@dataclass
class PlanResult:
    """Grasps (best first), why the other candidates were rejected, and where the time went [ms]."""

    grasps: list[PlannedGrasp]
    rejections: dict[str, int]
    timing_ms: dict[str, float]
    image: OrthoImage
    rewards: np.ndarray
    """(N, M, H', W') rewards of every planar grasp."""
    grid: PlanarGrid
    allowed: np.ndarray
    """(N, H', W') bool: output cells whose grasp centre lies over the bin floor."""
    warnings: list[str] = dataclasses.field(default_factory=list)
    """What of the gripper, bin and camera lies outside the model's training ranges (its card's
    ``provenance["cells"]``, :mod:`binpick.coverage`); empty when inside or when the card has none."""

    def to_dict(self) -> dict:
        return {
            "grasps": [g.to_dict() for g in self.grasps],
            "rejections": self.rejections,
            "timing_ms": self.timing_ms,
            "warnings": self.warnings,
        }


def plan_report(result: PlanResult, planner: Planner, model_name: str) -> dict:
    """The JSON object of ``binpick plan --json`` and of the service's ``POST /plan``: the result,
    the model's name, and the resolved settings it was planned with (gripper, bin, planner)."""
    from . import config as config_io

    return {
        **result.to_dict(),
        "model": str(model_name),
        "mode": planner.config.mode,
        "gripper": config_io.to_dict(planner.gripper),
        "bin": config_io.to_dict(planner.bin),
        "planner": config_io.to_dict(planner.config),
    }


def raised_cells(height_above_floor: np.ndarray, threshold: float) -> np.ndarray:
    """Where an orthographic image shows something raised: (H, W) bool.

    ``height_above_floor``: (H, W) float height [m] above the bin floor, NaN where unknown.  A cell
    is raised when it is known, at least ``threshold`` [m] high, and at least two of its four
    edge neighbours are too (cells outside the image count as not raised).  Isolated cells and
    isolated pairs, which is what depth noise makes, are dropped; every cell of a blob at least
    two cells wide, and of a one-cell-wide line, is kept.
    """
    with np.errstate(invalid="ignore"):  # NaN (unknown) compares False: not raised
        high = height_above_floor >= threshold
    padded = np.pad(high, 1).astype(np.int8)
    neighbours = padded[:-2, 1:-1] + padded[2:, 1:-1] + padded[1:-1, :-2] + padded[1:-1, 2:]
    return high & (neighbours >= 2)


def _trained_controller(card) -> LateralConfig | None:
    """The controller settings the model was trained with, if its card says."""
    trained = card.provenance.get("controller") if isinstance(card.provenance, dict) else None
    if not trained:
        return None
    from . import config as config_io

    return config_io.from_dict(LateralConfig, trained, "the model card's provenance.controller")


def card_controller(card) -> LateralConfig | None:
    """The controller settings a model plans with by default: those it was trained with, changed
    by its card's ``provenance["planning_controller"]`` (fields chosen after training, on
    development scenes; the card's ``planning_controller_note`` says why) where present."""
    trained = _trained_controller(card)
    changes = card.provenance.get("planning_controller") if isinstance(card.provenance, dict) else None
    if not changes:
        return trained
    from . import config as config_io

    return config_io.replaced(trained or LateralConfig(), changes, "the model card's provenance.planning_controller")


def _warn_if_other_controller(card, lateral: LateralConfig) -> None:
    """Warn when the model was trained with other controller settings than those it plans with.

    The controller is part of the primitive (paper Sec. III-C): the network learned the reward of
    grasps adapted by the settings in its card's ``provenance["controller"]``.  Cards without it
    (models trained by hand) are not checked.
    """
    trained = _trained_controller(card)
    if trained is None or trained == lateral:
        return
    differing = [
        f.name for f in dataclasses.fields(LateralConfig) if getattr(trained, f.name) != getattr(lateral, f.name)
    ]
    warnings.warn(
        "the model was trained with other controller settings: "
        + ", ".join(f"{k} {getattr(trained, k)} (trained) vs {getattr(lateral, k)} (now)" for k in differing),
        stacklevel=3,
    )


def _with_model_widths(gripper: Gripper, card) -> Gripper:
    """``gripper`` pre-shaped to the model's openings that its stroke allows (a prefix of the card's
    sorted ``primitive_widths``); CheckpointMismatch when it can open none."""
    widths = gripper.openable(card.primitive_widths)
    if not widths:
        raise CheckpointMismatch(
            f"the gripper opens at most {100 * gripper.max_stroke:.1f} cm, narrower than every opening the model "
            f"rates ({', '.join(f'{100 * w:.1f}' for w in card.primitive_widths)} cm)"
        )
    return gripper.with_widths(widths)


@dataclass(frozen=True)
class RewardChannels:
    """The network outputs a planner rates: each a (primitive, lateral variant) pair.

    ``model`` (P,) int: the channel in the model's reward output; ``primitive`` (P,) int: its
    primitive m; ``variant`` (P,): its :class:`~binpick.lateral.LateralVariant`, None for the
    model-based controller.  A model's reward channels are primitive-major (m * V + v).
    """

    model: np.ndarray
    primitive: np.ndarray
    variant: tuple

    @staticmethod
    def of(card, primitives: int, policy: str) -> "RewardChannels":
        """The channels of the first ``primitives`` openings of ``card``'s model under ``policy``."""
        count = card.variant_count
        if policy == "learned" and not card.lateral_variants:
            raise CheckpointMismatch(
                "the model rates no lateral variants (it was trained with the model-based controller): "
                "plan with --lateral model-based"
            )
        variants = range(count) if policy == "learned" else range(1)
        pairs = [(m, v) for m in range(primitives) for v in variants]
        return RewardChannels(
            np.array([m * count + v for m, v in pairs], dtype=np.int64),
            np.array([m for m, _ in pairs], dtype=np.int64),
            tuple(card.lateral_variants[v] if v else None for _, v in pairs),
        )

    def variant_name(self, channel: int) -> str:
        variant = self.variant[channel]
        return "model" if variant is None else variant.name


class Planner:
    """Plans grasps for one gripper, bin and reward model (see the module docstring).

    Reward arrays and candidate channel indices (``m``) refer to :attr:`channels`: one per
    primitive for a model-based-lateral plan, one per (primitive, variant) for a learned one.
    The image size, margin and ``lateral_policy`` of :attr:`config` are read when the planner is
    made; on a live planner change only how grasps are selected (a new policy needs a new planner).
    """

    def __init__(self, model, gripper: Gripper, bin: Bin, config: PlannerConfig | None = None):
        self.model = model
        self.bin = bin
        config = config or PlannerConfig()
        card = model.card
        self.gripper = gripper = _with_model_widths(gripper, card)
        if config.lateral is None:
            config = replace(config, lateral=card_controller(card) or LateralConfig())
        else:
            _warn_if_other_controller(card, config.lateral)
        self.config = config
        """The resolved settings (``lateral`` filled in)."""
        self._ranges = card.provenance.get("cells") if isinstance(card.provenance, dict) else None
        self.outside_training = outside_training(self._ranges, gripper, bin)
        """What of the gripper and bin lies outside the model's training ranges (:mod:`binpick.coverage`)."""
        if self.outside_training:
            warnings.warn("outside the model's training: " + "; ".join(self.outside_training), stacklevel=2)
        self.controller = LateralController(gripper, self.config.lateral)
        self.spec = OrthoSpec.for_bin(bin, card.pixels_per_metre, self.config.margin)
        self.interior = self.spec.bin_interior(bin)
        size = self.config.image_size or self._covering_size()
        stride = card.network.stride
        size = card.window_size + stride * ((size - card.window_size + stride - 1) // stride)
        self.grid = PlanarGrid(
            default_angles(card.rotations), size, card.network.receptive_field, card.pixels_per_metre, stride
        )
        k, i, j = np.indices(self.grid.shape)
        x, y, a = self.grid.pose(k, i, j)
        # Candidate centres must lie over the bin's floor (rewards elsewhere are never chosen).
        self.allowed = bin.contains_in_plane(self.spec.T_world_plane, x, y, margin=0.005)
        # ... and both fingertips inside the bin, per primitive (the controller's ``outside_bin``
        # check for the whole grid at once: near the walls most top-rated candidates fail it).
        self.fingers_inside = np.stack(
            [self.controller.fingers_inside_bin(self.spec, bin, x, y, a, width) for width in gripper.primitive_widths],
            axis=1,
        )
        """(rotations, primitives, rows, columns) bool."""
        self.channels = RewardChannels.of(card, gripper.primitive_count, self.config.lateral_policy)
        """The reward channels planned with: (primitive, lateral variant) pairs."""
        self._fingers_inside_channels = self.fingers_inside[:, self.channels.primitive]
        """(rotations, channels, rows, columns) bool: :attr:`fingers_inside` of each channel's primitive."""
        floor = bin.floor_height(*self.spec.pixel_to_plane(*np.indices(self.spec.shape)))
        self._image_floor = floor.astype(np.float32)
        """(H, W) height [m] of the floor under each cell of the orthographic image."""
        self._network_above_floor = self.config.network_heights == "above_floor" and bool(np.any(floor))
        """Whether the network is shown heights above ``_image_floor`` (False: above the image plane,
        for ``network_heights="above_plane"`` or where the two are the same, a level floor)."""
        rows, cols = self.spec.plane_to_pixel(x, y)
        self._centre_pixel = (
            np.clip(np.rint(rows).astype(int), 0, self.spec.shape[0] - 1),
            np.clip(np.rint(cols).astype(int), 0, self.spec.shape[1] - 1),
        )

    def _covering_size(self) -> int:
        half_diagonal = 0.5 * math.hypot(*self.bin.inner_size)
        return int(math.ceil(2 * half_diagonal * self.spec.pixels_per_metre)) + self.model.card.window_size

    def _smoothed(self, rewards: np.ndarray) -> np.ndarray:
        """(N, M, H', W') float32 ``rewards`` blurred over (H', W') by ``config.smoothing`` (or as they are)."""
        if not self.config.smoothing:
            return rewards
        sigma = self.config.smoothing * self.grid.pixels_per_metre / self.grid.stride  # [output cells]
        maps = rewards.reshape(-1, *rewards.shape[2:])
        return np.stack([cv2.GaussianBlur(r, (0, 0), sigma, borderType=cv2.BORDER_REPLICATE) for r in maps]).reshape(
            rewards.shape
        )

    def _refined(
        self,
        channels: np.ndarray,
        x: np.ndarray,
        y: np.ndarray,
        a: np.ndarray,
        m: np.ndarray,
        estimate: np.ndarray,
        count: int,
    ):
        """The first ``count`` candidates moved to the best of 27 poses around their output cell.

        ``channels``: (H, W, C) float32 network input laid out by ``self.spec``; ``x``, ``y`` [m],
        ``a`` [rad] (plane frame), ``m`` (primitive) and ``estimate`` (reward) of the candidates
        in selection order, shape (n,).  The network has only rated the poses of its output grid
        (every ``stride`` pixels, every angle step); between them a grasp may be better centred.
        Each of the first ``count`` is re-rated on windows shifted by half a stride along the jaw
        axis and across it and turned by half an angle step (3 x 3 x 3 poses, its own primitive),
        and takes the best.  Returns new (x, y, a, estimate), shape (n,), in the same order.
        """
        count = min(count, len(x))
        half_step = 0.5 * self.grid.stride / self.grid.pixels_per_metre  # [m]
        angles = self.grid.angles
        half_turn = 0.5 * (angles[1] - angles[0]) if len(angles) > 1 else 0.0  # [rad]
        along, across, turn = np.stack(np.meshgrid(*[(-1.0, 0.0, 1.0)] * 3, indexing="ij")).reshape(3, -1) * np.array(
            [[half_step], [half_step], [half_turn]]
        )  # (27,) each, grasp frame
        ca, sa = np.cos(a[:count, None]), np.sin(a[:count, None])
        poses = np.stack(
            [
                x[:count, None] + ca * along - sa * across,
                y[:count, None] + sa * along + ca * across,
                a[:count, None] + turn,
            ],
            axis=-1,
        )  # (count, 27, 3)
        windows = np.stack(
            [
                crop_window(channels, self.spec, px, py, pa, self.model.card.window_size, fill=0.0)
                for px, py, pa in poses.reshape(-1, 3)
            ]
        )
        rated = self.model.rewards(np.ascontiguousarray(np.moveaxis(windows, -1, 1)))[:, self.channels.model, 0, 0]
        rated = rated.reshape(count, along.size, -1)[np.arange(count), :, m[:count]]  # (count, 27), own channel
        best = rated.argmax(axis=1)
        x, y, a, estimate = x.copy(), y.copy(), a.copy(), estimate.astype(np.float64)
        x[:count], y[:count], a[:count] = poses[np.arange(count), best].T
        estimate[:count] = rated[np.arange(count), best]
        return x, y, a, estimate

    def orthographic(self, frame: RGBDFrame) -> OrthoImage:
        """The frame as an orthographic image of the bin, everything outside painted as rim.

        A bin without walls is a region of a table: outside it the image keeps what the camera
        sees, so the table goes on instead of ending in a cliff of unknown cells (which the network
        would read as an edge worth grasping).  The height range reaches up to the camera
        (:meth:`OrthoSpec.reaching_up_to`): however high something stands, it is seen.
        """
        spec = self.spec.reaching_up_to(frame.camera.T_world_cam)
        image = render_depth(frame.depth, frame.camera, spec, frame.color)
        if self.bin.wall_height <= 0:
            return image
        return image.masked(self.interior, fill_height=self.bin.wall_height)

    def _looks_empty(self, image: OrthoImage, allowed: np.ndarray) -> bool:
        """Whether the bin's floor was seen (at least half of the candidate centres over it measured)
        and no centre is on something raised (``allowed``: (rotations, rows, columns) bool, the
        centres that passed the ``min_centre_height`` rule): then "no grasp" means "the bin is empty"."""
        known = np.isfinite(image.height)[self._centre_pixel][self.allowed]
        return bool(known.size and known.mean() >= 0.5 and not allowed.any())

    def plan(
        self, frame: RGBDFrame, rng: np.random.Generator | None = None, selection: str | None = None, avoid=()
    ) -> PlanResult:
        """Ranked collision-free 6-DoF grasps for ``frame`` (see the module docstring).

        ``avoid``: points (3,) in the world frame [m], e.g. the TCPs of grasps that just failed on
        this bin; candidates centred within ``avoid_radius`` of one (measured in the image plane)
        are skipped, so that an unchanged scene does not get the same failed grasp again.
        """
        rng = rng or np.random.default_rng(0)
        started = time.perf_counter()
        image, above_floor, channels, stack = self._network_input(frame)
        allowed = self._allowed_centres(above_floor)
        mask = allowed[:, None] & self._fingers_inside_channels  # (N, P, H', W'): the cells that can be candidates
        processed = time.perf_counter()
        rewards = self._rewards(stack, mask)
        inferred = time.perf_counter()
        rejections: Counter[str] = Counter()
        candidates = self._candidates(image, rewards, mask, allowed, rng, selection, rejections)
        refining = 0.0  # [s], counted as inference: it is the network's time
        if self.config.refine and len(candidates):
            refining = time.perf_counter()
            candidates = self._refined_candidates(channels, candidates)
            refining = time.perf_counter() - refining
        to_grasp = _GraspFrames(self.spec, frame, self.gripper, self.channels)
        grasps, shallow = self._adapt_in_order(image, candidates, avoid, rejections, to_grasp)
        if not grasps and self.config.fallback:
            grasps = self._fallback(image, candidates, shallow, to_grasp)
        adapted = time.perf_counter()
        timing = {
            "processing": 1e3 * (processed - started),
            "inference": 1e3 * (inferred - processed + refining),
            "adaption": 1e3 * (adapted - inferred - refining),
            "overall": 1e3 * (adapted - started),
        }
        outside = self.outside_training + camera_outside_training(self._ranges, frame.camera.T_world_cam, self.bin)
        return PlanResult(grasps, dict(rejections), timing, image, rewards, self.grid, allowed, outside)

    def _network_input(self, frame: RGBDFrame):
        """(orthographic image, its heights above the floor (H, W) [m], the network's input
        channels (H, W, C) float32, the rotated batch (N, C, S, S) float32)."""
        card = self.model.card
        if card.inputs.channels == 4 and frame.color is None:
            raise FrameError("the model needs colour (RGBD), but the frame has no colour image")
        image = self.orthographic(frame)
        above_floor = image.height - self._image_floor  # (H, W) [m]
        heights = above_floor if self._network_above_floor else image.height
        channels = network_input(heights, image.color, card.inputs)
        return image, above_floor, channels, rotate_stack(channels, self.spec, self.grid, fill=0.0)

    def _allowed_centres(self, above_floor: np.ndarray) -> np.ndarray:
        """(N, H', W') bool: output cells whose centre lies over the bin floor, on something raised
        (``min_centre_height``) unless that rule is off."""
        if self.config.min_centre_height is None:
            return self.allowed
        return self.allowed & raised_cells(above_floor, self.config.min_centre_height)[self._centre_pixel]

    def _rewards(self, stack: np.ndarray, mask: np.ndarray) -> np.ndarray:
        """(N, M, H', W') float32 rewards of the rotated images ``stack`` (N, S, S, C) float32.

        With ``rate_candidates_only`` the network rates only the cells where ``mask`` holds for some
        channel (the others read 0): the split network (:mod:`binpick.model.sparse`) where the
        model has one, else the whole network on each rotation's bounding box of ``mask``.  A fully
        convolutional network gives those cells what the whole image would give them.
        """
        channels = self.channels.model  # the model's first openings (those the gripper opens), the variants used
        if not self.config.rate_candidates_only or self.config.smoothing:
            return self.model.rewards(np.ascontiguousarray(np.moveaxis(stack, -1, 1)))[:, channels]
        split = getattr(self.model, "split", None)
        layers = head_layers(self.model.card.network, split.hidden_layers) if split is not None else None

        def rate_window(crop):
            return self.model.rewards(crop)[:, channels]

        def rate_cells(crop, indices):
            return self.model.cell_rewards(crop, indices)[:, channels]

        stride, window, cells = self.grid.stride, self.grid.window_size, mask.any(axis=1)
        parallel = getattr(self.model, "map", None)
        return rate_candidates(rate_window, rate_cells, stack, cells, stride, window, layers, len(channels), parallel)

    def _ranked(self, rewards: np.ndarray) -> np.ndarray:
        """(N, P, H', W') what the candidates are ordered by: the rewards, smoothed where asked, less
        ``lateral_margin`` for every variant other than the model-based one."""
        ranked = self._smoothed(rewards)
        if self.config.lateral_margin:
            other = np.array([variant is not None for variant in self.channels.variant])
            ranked = ranked - self.config.lateral_margin * other[None, :, None, None]
        return ranked

    def _candidates(
        self,
        image: OrthoImage,
        rewards: np.ndarray,
        mask: np.ndarray,
        allowed: np.ndarray,
        rng,
        selection,
        rejections: Counter,
    ) -> _Candidates:
        """Candidates in selection order among the cells of ``mask``; an empty order is counted in
        ``rejections`` as an empty bin or as nothing over the bin."""
        cfg = self.config
        order = select(
            self._ranked(rewards),
            selection or cfg.selection,
            rng,
            mask,
            count=cfg.max_candidates,
            temperature=cfg.temperature,
            epsilon=cfg.epsilon,
            k=cfg.top_k,
        )
        if order.size == 0:
            empty = cfg.min_centre_height is not None and self._looks_empty(image, allowed)
            rejections["bin_looks_empty" if empty else "no_candidate_over_the_bin"] += 1
        k, m, i, j = np.unravel_index(order, rewards.shape)
        x, y, a = self.grid.pose(k, i, j)
        return _Candidates(k, m, i, j, x, y, a, rewards[k, m, i, j])

    def _refined_candidates(self, channels: np.ndarray, c: _Candidates) -> _Candidates:
        """The first ``config.refine`` candidates refined (:meth:`_refined`), best first, then the rest as they were."""
        x, y, a, estimate = self._refined(channels, c.x, c.y, c.a, c.m, c.estimate, self.config.refine)
        head = min(self.config.refine, len(c))
        reorder = np.concatenate([np.argsort(-estimate[:head], kind="stable"), np.arange(head, len(c))])
        return _Candidates(c.k, c.m, c.i, c.j, x, y, a, estimate).reordered(reorder)

    def _adapt_in_order(
        self, image: OrthoImage, c: _Candidates, avoid, rejections: Counter, to_grasp: _GraspFrames
    ) -> tuple[list[PlannedGrasp], list[int]]:
        """Candidates through NMS, the points to avoid and the controller, in order, until
        ``config.grasps`` are accepted (``spread`` apart where enough are, then ``nms_radius``).
        Returns (accepted grasps in selection order, indices of candidates rejected only as too
        shallow, kept ``nms_radius`` apart: the fallback)."""
        cfg = self.config
        T_plane_world = invert_transform(self.spec.T_world_plane)
        avoid_xy = [tuple((T_plane_world @ np.append(np.asarray(p, dtype=float), 1.0))[:2]) for p in avoid]
        state = _Ranking()
        spread = max(cfg.nms_radius, cfg.spread) if cfg.grasps > 1 else cfg.nms_radius
        set_aside = self._adapt_pass(range(len(c)), spread, image, c, avoid_xy, rejections, to_grasp, state)
        if len(state.grasps) < cfg.grasps:  # too few far apart: the nearer ones fill the list
            set_aside = self._adapt_pass(set_aside, cfg.nms_radius, image, c, avoid_xy, rejections, to_grasp, state)
        rejections["near_a_better_grasp"] += len(set_aside)
        if not rejections["near_a_better_grasp"]:
            del rejections["near_a_better_grasp"]
        in_selection_order = sorted(zip(state.order, state.grasps), key=lambda pair: pair[0])
        return [replace(grasp, rank=rank) for rank, (_, grasp) in enumerate(in_selection_order)], state.shallow

    def _adapt_pass(
        self, order, radius: float, image, c: _Candidates, avoid_xy, rejections: Counter, to_grasp, state: _Ranking
    ) -> list[int]:
        """Adapt the candidates of ``order`` that lie ``radius`` from every kept grasp into ``state``
        until it holds ``config.grasps``; returns those set aside for being nearer (not adapted)."""
        cfg = self.config
        set_aside = []
        for n in order:
            if len(state.grasps) >= cfg.grasps:
                break
            centre = (float(c.x[n]), float(c.y[n]))
            if radius > 0 and near_any(centre, state.kept_xy, radius):
                set_aside.append(n)
                continue
            if avoid_xy and near_any(centre, avoid_xy, cfg.avoid_radius):
                rejections["near_a_failed_grasp"] += 1
                continue
            result = self._adapt(image, c, n)
            if result.accepted:
                state.grasps.append(to_grasp(len(state.grasps), c, n, result))
                state.kept_xy.append(centre)
                state.order.append(n)
                continue
            rejections[result.rejection.value] += 1
            if (
                result.rejection is Rejection.TOO_SHALLOW
                and len(state.shallow) < _FALLBACK_CANDIDATES * cfg.grasps
                and not (cfg.nms_radius > 0 and near_any(centre, state.shallow_xy, cfg.nms_radius))
            ):
                state.shallow.append(n)
                state.shallow_xy.append(centre)
        return set_aside

    def _adapt(self, image: OrthoImage, c: _Candidates, n: int, check_depth: bool = True):
        """The controller's adaptation of candidate ``n``, with its channel's primitive and lateral variant."""
        channel = int(c.m[n])
        primitive, variant = int(self.channels.primitive[channel]), self.channels.variant[channel]
        return self.controller.adapt(
            image,
            float(c.x[n]),
            float(c.y[n]),
            float(c.a[n]),
            primitive,
            self.config.mode,
            self.bin,
            check_depth=check_depth,
            variant=variant,
        )

    def _fallback(
        self, image: OrthoImage, c: _Candidates, shallow: list[int], to_grasp: _GraspFrames
    ) -> list[PlannedGrasp]:
        """The too-shallow candidates adapted again without the depth check (for b and c), marked relaxed."""
        grasps: list[PlannedGrasp] = []
        for n in shallow:
            result = self._adapt(image, c, n, check_depth=False)
            if result.accepted:
                grasps.append(to_grasp(len(grasps), c, n, result, Rejection.TOO_SHALLOW.value))
                if len(grasps) >= self.config.grasps:
                    break
        return grasps


@dataclass
class _Ranking:
    """What :meth:`Planner._adapt_in_order` has accepted and set aside so far."""

    grasps: list = dataclasses.field(default_factory=list)
    order: list = dataclasses.field(default_factory=list)
    """Each accepted grasp's position in the selection order (the returned list keeps that order)."""
    kept_xy: list = dataclasses.field(default_factory=list)
    """Plane positions (x, y) [m] of the accepted grasps."""
    shallow: list = dataclasses.field(default_factory=list)
    """Indices of candidates rejected only as too shallow (the fallback), ``nms_radius`` apart."""
    shallow_xy: list = dataclasses.field(default_factory=list)


@dataclass(frozen=True)
class _Candidates:
    """Candidates in selection order, (n,) arrays each: output index (rotation k, reward channel m
    of :class:`RewardChannels`, row i, column j), planar pose (x, y [m], a [rad]) in the plane
    frame, and the estimated reward."""

    k: np.ndarray
    m: np.ndarray
    i: np.ndarray
    j: np.ndarray
    x: np.ndarray
    y: np.ndarray
    a: np.ndarray
    estimate: np.ndarray

    def __len__(self) -> int:
        return len(self.k)

    def reordered(self, order: np.ndarray) -> _Candidates:
        """The same candidates in the order of the index array ``order`` (n,)."""
        return _Candidates(*(getattr(self, f.name)[order] for f in dataclasses.fields(self)))


class _GraspFrames:
    """Turns an adapted candidate into a :class:`PlannedGrasp` with its poses in the plane, world and camera frames."""

    def __init__(self, spec: OrthoSpec, frame: RGBDFrame, gripper: Gripper, channels: RewardChannels):
        self.T_world_plane = spec.T_world_plane
        self.T_cam_plane = invert_transform(frame.camera.T_world_cam) @ spec.T_world_plane
        self.gripper = gripper
        self.channels = channels

    def __call__(self, rank: int, c: _Candidates, n: int, result, relaxed: str | None = None) -> PlannedGrasp:
        pose_plane = Pose(float(c.x[n]), float(c.y[n]), result.z, float(c.a[n]), result.b, result.c)
        T_plane = pose_plane.to_matrix()
        T_world = self.T_world_plane @ T_plane
        T_cam = self.T_cam_plane @ T_plane
        channel = int(c.m[n])
        primitive = int(self.channels.primitive[channel])
        return PlannedGrasp(
            rank,
            float(c.estimate[n]),
            primitive,
            self.gripper.width(primitive),
            pose_plane,
            Pose.from_matrix(T_world),
            Pose.from_matrix(T_cam),
            T_world,
            T_cam,
            (int(c.k[n]), primitive, int(c.i[n]), int(c.j[n])),
            relaxed,
            bool(result.collision_free),
            self.channels.variant_name(channel),
        )
