"""The planner: RGBD frame + camera model (+ bin) -> ranked, adapted, collision-checked 6-DoF grasps.

This is the library's front door (paper Sec. III-B to III-D)::

    frame -> orthographic image of the bin floor (outside of the bin painted as wall)
          -> N pre-rotated images -> psi -> rewards over (rotation, primitive, row, column)
          -> candidates in selection order -> C_bc: z, b, c and the checks (rejection sampling)
          -> the first ``grasps`` accepted, with their poses in the world and camera frames.

When no candidate passes every check, the ``too_shallow`` ones (a finger lands on something before
the fingertips are deep enough) are tried again at ``shallow_depth`` and, with ``fallback=True``,
without the depth check (:mod:`binpick.planner.relaxed`; such grasps come back marked ``relaxed``);
else no grasp is returned and the rejection counts say why.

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
the paper's "Planar + Model"), ``planar`` (b = c = 0).  Nothing to grasp is never a traceback.
"""

from __future__ import annotations

import math
import time
import warnings
from collections import Counter
from dataclasses import replace

import cv2
import numpy as np

from ..cell.coverage import NO_RANGES, camera_outside_training, coverage_checks, outside_training
from ..errors import ConfigError, FrameError
from ..frame import RGBDFrame
from ..geometry import invert_transform
from ..gripper import Gripper
from ..lateral import LateralConfig, LateralController, Rejection
from ..lateral.config import LATERAL_POLICIES
from ..model.inputs import network_input
from ..model.protocol import GraspRater, ParallelGraspRater, SparseGraspRater
from ..model.selection import Selection, near_any
from ..model.sparse import head_layers, rate_candidates
from ..ortho import OrthoImage, OrthoSpec, render_depth
from ..window import PlanarGrid, default_angles, rotate_stack
from ..workspace import Bin
from .candidates import Candidates, GraspFrames, Ranking, raised_cells, refined
from .card import RewardChannels, card_controller, warn_if_other_controller, with_model_widths
from .config import PlannerConfig
from .relaxed import fallback_indices, relaxed_grasps
from .result import PlannedGrasp, PlanResult

__all__ = ["Planner"]


_BEYOND_RIM = 0.01
"""[m] Outside the bin, what stands more than this above the rim keeps its measured height."""


class Planner:
    """Plans grasps for one gripper, bin and reward model (see the module docstring).

    Reward arrays and candidate channel indices (``m``) refer to :attr:`channels`: one per
    primitive for a model-based-lateral plan, one per (primitive, variant) for a learned one.
    The model and :attr:`config` are fixed when the planner is made (both read-only): what varies
    per plan (the selection, the lateral policy, points to avoid) is an argument of :meth:`plan`.
    """

    def __init__(self, model: GraspRater, gripper: Gripper, bin: Bin, config: PlannerConfig | None = None):
        self.bin = bin
        config = config or PlannerConfig()
        card = model.card
        self.gripper = gripper = with_model_widths(gripper, card)
        if config.lateral is None:
            config = replace(config, lateral=card_controller(card) or LateralConfig())
        else:
            warn_if_other_controller(card, config.lateral)
        self._model, self._config = model, config
        self._ranges = card.provenance.get("cells") if isinstance(card.provenance, dict) else None
        self.outside_training = outside_training(self._ranges, gripper, bin)
        """What of the gripper and bin lies outside the model's training ranges (:mod:`binpick.cell.coverage`)."""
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
        self._channels: dict[str, RewardChannels] = {}
        """Per lateral policy, the reward channels planned with (made on first use)."""
        self.channels_for(self._config.lateral_policy)  # the default policy must fit the model (else refused now)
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

    @property
    def model(self):
        """The reward model (:class:`~binpick.model.protocol.GraspRater`); fixed when the planner is made."""
        return self._model

    @property
    def config(self) -> PlannerConfig:
        """The resolved settings (``lateral`` filled in); read-only (a new setting needs a new planner)."""
        return self._config

    @property
    def channels(self) -> RewardChannels:
        """The reward channels of the default lateral policy (``config.lateral_policy``)."""
        return self.channels_for(self._config.lateral_policy)

    def channels_for(self, policy: str) -> RewardChannels:
        """The reward channels planned with under lateral ``policy``: (primitive, variant) pairs."""
        if policy not in self._channels:
            if policy not in LATERAL_POLICIES:
                raise ConfigError(f"lateral_policy must be one of {', '.join(LATERAL_POLICIES)}, got {policy!r}")
            self._channels[policy] = RewardChannels.of(self._model.card, self.gripper.primitive_count, policy)
        return self._channels[policy]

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
        # What stands beyond the rim more than 1 cm taller than it (a fit too small, a neighbour's
        # tall box) keeps its height: an obstacle, not ground at the rim's height.
        return image.masked(self.interior, fill_height=self.bin.wall_height, taller_than_fill=_BEYOND_RIM)

    def _looks_empty(self, image: OrthoImage, allowed: np.ndarray) -> bool:
        """Whether the bin's floor was seen (at least half of the candidate centres over it measured)
        and no centre is on something raised (``allowed``: (rotations, rows, columns) bool, the
        centres that passed the ``min_centre_height`` rule): then "no grasp" means "the bin is empty"."""
        known = np.isfinite(image.height)[self._centre_pixel][self.allowed]
        return bool(known.size and known.mean() >= 0.5 and not allowed.any())

    def plan(
        self,
        frame: RGBDFrame,
        rng: np.random.Generator | None = None,
        selection: Selection | str | None = None,
        avoid=(),
        lateral_policy: str | None = None,
    ) -> PlanResult:
        """Ranked collision-free 6-DoF grasps for ``frame`` (see the module docstring).

        What may vary from one call to the next: ``selection`` (a :class:`Selection`, a method
        name with the config's parameters, or None: ``config.default_selection``), ``avoid``
        (points (3,) in the world frame [m], e.g. the TCPs of grasps that just failed on this bin;
        candidates centred within ``avoid_radius`` of one, measured in the image plane, are
        skipped, so that an unchanged scene does not get the same failed grasp again) and
        ``lateral_policy`` (None: ``config.lateral_policy``).
        """
        rng = rng or np.random.default_rng(0)
        selection = self._selection(selection)
        reward_channels = self.channels_for(lateral_policy or self._config.lateral_policy)
        started = time.perf_counter()
        image, above_floor, channels, stack = self._network_input(frame)
        allowed = self._allowed_centres(above_floor)
        # (N, P, H', W'): the cells that can be candidates (centred over the bin, fingertips inside)
        mask = allowed[:, None] & self.fingers_inside[:, reward_channels.primitive]
        processed = time.perf_counter()
        rewards = self._rewards(stack, mask, reward_channels)
        inferred = time.perf_counter()
        rejections: Counter[str] = Counter()
        ranked = self._ranked(rewards, reward_channels)
        candidates = self._candidates(image, rewards, ranked, mask, allowed, rng, selection, rejections)
        refining = 0.0  # [s], counted as inference: it is the network's time
        if self.config.refine and len(candidates):
            refining = time.perf_counter()
            candidates = self._refined_candidates(channels, candidates, reward_channels)
            refining = time.perf_counter() - refining
        to_grasp = GraspFrames(self.spec, frame, self.gripper, reward_channels)
        grasps, too_shallow = self._adapt_in_order(image, candidates, avoid, rejections, to_grasp)
        if not grasps:
            grasps = self._relaxed(image, candidates, too_shallow, to_grasp)
        adapted = time.perf_counter()
        timing = {
            "processing": 1e3 * (processed - started),
            "inference": 1e3 * (inferred - processed + refining),
            "adaption": 1e3 * (adapted - inferred - refining),
            "overall": 1e3 * (adapted - started),
        }
        result = PlanResult(grasps, dict(rejections), timing, image, rewards, self.grid, allowed)
        return self._with_coverage(result, frame)

    def _with_coverage(self, result: PlanResult, frame: RGBDFrame) -> PlanResult:
        """``result`` with the frame's warnings, what lies outside the model's training and which
        of those checks ran (:mod:`binpick.cell.coverage`)."""
        camera = frame.camera
        outside = camera_outside_training(self._ranges, camera.T_world_cam, self.bin, focal_length=camera.intrinsics.fx)
        checked = coverage_checks(self._ranges)
        result.warnings = [*frame.warnings, *self.outside_training, *outside, *([] if checked else [NO_RANGES])]
        result.coverage_checked = checked
        return result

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

    def _rewards(self, stack: np.ndarray, mask: np.ndarray, reward_channels: RewardChannels) -> np.ndarray:
        """(N, M, H', W') float32 rewards of the rotated images ``stack`` (N, S, S, C) float32.

        With ``rate_candidates_only`` the network rates only the cells where ``mask`` holds for some
        channel (the others read 0): the split network (:mod:`binpick.model.sparse`) where the
        model has one, else the whole network on each rotation's bounding box of ``mask``.  A fully
        convolutional network gives those cells what the whole image would give them.
        """
        channels = reward_channels.model  # the model's first openings (those the gripper opens), the variants used
        if not self.config.rate_candidates_only or self.config.smoothing:
            return self.model.rewards(np.ascontiguousarray(np.moveaxis(stack, -1, 1)))[:, channels]
        sparse = isinstance(self.model, SparseGraspRater) and self.model.split is not None
        layers = head_layers(self.model.card.network, self.model.split.hidden_layers) if sparse else None

        def rate_window(crop):
            return self.model.rewards(crop)[:, channels]

        def rate_cells(crop, indices):
            return self.model.cell_rewards(crop, indices)[:, channels]

        stride, window, cells = self.grid.stride, self.grid.window_size, mask.any(axis=1)
        parallel = self.model.map if isinstance(self.model, ParallelGraspRater) else None
        return rate_candidates(rate_window, rate_cells, stack, cells, stride, window, layers, len(channels), parallel)

    def _ranked(self, rewards: np.ndarray, reward_channels: RewardChannels) -> np.ndarray:
        """(N, P, H', W') what the candidates are ordered by: the rewards, smoothed where asked, less
        ``lateral_margin`` for every variant other than the model-based one, less ``widest_penalty``
        for the widest opening."""
        ranked = self._smoothed(rewards)
        if self.config.lateral_margin:
            other = np.array([variant is not None for variant in reward_channels.variant])
            ranked = ranked - self.config.lateral_margin * other[None, :, None, None]
        if self.config.widest_penalty:
            widest = reward_channels.primitive == reward_channels.primitive.max()
            ranked = ranked - self.config.widest_penalty * widest[None, :, None, None]
        return ranked

    def _candidates(
        self,
        image: OrthoImage,
        rewards: np.ndarray,
        ranked: np.ndarray,
        mask: np.ndarray,
        allowed: np.ndarray,
        rng: np.random.Generator,
        selection: Selection,
        rejections: Counter,
    ) -> Candidates:
        """Candidates in ``selection`` order of ``ranked`` among the cells of ``mask`` (each with its
        own reward of ``rewards``); an empty order is counted in ``rejections`` as an empty bin or
        as nothing over the bin."""
        cfg = self.config
        order = selection.order(ranked, rng, mask, cfg.max_candidates)
        if order.size == 0:
            empty = cfg.min_centre_height is not None and self._looks_empty(image, allowed)
            rejections["bin_looks_empty" if empty else "no_candidate_over_the_bin"] += 1
        k, m, i, j = np.unravel_index(order, rewards.shape)
        x, y, a = self.grid.pose(k, i, j)
        return Candidates(k, m, i, j, x, y, a, rewards[k, m, i, j])

    def _selection(self, selection: Selection | str | None) -> Selection:
        if selection is None:
            return self._config.default_selection
        return selection if isinstance(selection, Selection) else self._config.selection_with(selection)

    def _refined_candidates(self, channels: np.ndarray, c: Candidates, reward_channels: RewardChannels) -> Candidates:
        """The first ``config.refine`` candidates refined (:func:`~binpick.planner.candidates.refined`),
        best first, then the rest as they were."""
        x, y, a, estimate = refined(
            self.model,
            self.spec,
            self.grid,
            channels,
            c.x,
            c.y,
            c.a,
            c.m,
            c.estimate,
            self.config.refine,
            reward_channels.model,
        )
        head = min(self.config.refine, len(c))
        reorder = np.concatenate([np.argsort(-estimate[:head], kind="stable"), np.arange(head, len(c))])
        return Candidates(c.k, c.m, c.i, c.j, x, y, a, estimate).reordered(reorder)

    def _adapt_in_order(
        self, image: OrthoImage, c: Candidates, avoid, rejections: Counter, to_grasp: GraspFrames
    ) -> tuple[list[PlannedGrasp], list[int]]:
        """Candidates through NMS, the points to avoid and the controller, in order, until
        ``config.grasps`` are accepted (``spread`` apart where enough are, then ``nms_radius``).
        Returns (accepted grasps in selection order, indices of the candidates rejected as too
        shallow, in the order they were tried)."""
        cfg = self.config
        T_plane_world = invert_transform(self.spec.T_world_plane)
        avoid_xy = [tuple((T_plane_world @ np.append(np.asarray(p, dtype=float), 1.0))[:2]) for p in avoid]
        state = Ranking()
        spread = max(cfg.nms_radius, cfg.spread) if cfg.grasps > 1 else cfg.nms_radius
        set_aside = self._adapt_pass(range(len(c)), spread, image, c, avoid_xy, rejections, to_grasp, state)
        if len(state.grasps) < cfg.grasps:  # too few far apart: the nearer ones fill the list, marked
            first = len(state.grasps)
            set_aside = self._adapt_pass(set_aside, cfg.nms_radius, image, c, avoid_xy, rejections, to_grasp, state)
            state.grasps[first:] = [replace(grasp, spread_fill_in=True) for grasp in state.grasps[first:]]
        rejections["near_a_better_grasp"] += len(set_aside)
        if not rejections["near_a_better_grasp"]:
            del rejections["near_a_better_grasp"]
        in_selection_order = sorted(zip(state.order, state.grasps), key=lambda pair: pair[0])
        grasps = [replace(grasp, rank=rank) for rank, (_, grasp) in enumerate(in_selection_order)]
        return grasps, state.too_shallow

    def _adapt_pass(
        self, order, radius: float, image, c: Candidates, avoid_xy, rejections: Counter, to_grasp, state: Ranking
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
            result = self._adapt(image, c, n, to_grasp.channels)
            if result.accepted:
                state.grasps.append(to_grasp(len(state.grasps), c, n, result))
                state.kept_xy.append(centre)
                state.order.append(n)
                continue
            rejections[result.rejection.value] += 1
            if result.rejection is Rejection.TOO_SHALLOW:
                state.too_shallow.append(n)
        return set_aside

    def _adapt(
        self, image: OrthoImage, c: Candidates, n: int, channels: RewardChannels, check_depth=True, controller=None
    ):
        """The adaptation of candidate ``n`` by ``controller`` (None: the planner's), with its
        channel's primitive and lateral variant."""
        channel = int(c.m[n])
        primitive, variant = int(channels.primitive[channel]), channels.variant[channel]
        return (controller or self.controller).adapt(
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

    def _relaxed(
        self, image: OrthoImage, c: Candidates, too_shallow: list, to_grasp: GraspFrames
    ) -> list[PlannedGrasp]:
        """Where nothing passed: the ``too_shallow`` candidates (indices) again at ``shallow_depth``, then
        the fallback's few of them without the depth check."""
        grasps, channels, count = [], to_grasp.channels, self.config.grasps
        if self.config.shallow_depth:
            lateral = replace(self.controller.config, min_grasp_depth=self.config.shallow_depth)
            shallower = LateralController(self.gripper, lateral)
            grasps = relaxed_grasps(
                lambda n: self._adapt(image, c, n, channels, controller=shallower), too_shallow, c, to_grasp, count
            )
        if not grasps and self.config.fallback:
            grasps = relaxed_grasps(
                lambda n: self._adapt(image, c, n, channels, check_depth=False),
                fallback_indices(too_shallow, c, count, self.config.nms_radius),
                *(c, to_grasp, count),
            )
        return grasps
