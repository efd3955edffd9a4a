"""A collector: one cell and its planner, playing training scenes and yielding their attempts.

Each attempt: observe the pick bin, plan with the newest checkpoint of the run and the schedule's
selection (uniformly random grasps before the first model), execute the first accepted grasp, and
keep it with the orthographic crop around it.  An empty bin, nothing graspable, or the scene's
attempt limit starts the next scene.  The cell of each episode comes from the run's
:class:`~binpick.cell.source.CellSource`; the collector re-plans for its gripper and bin when it
changes and for a new checkpoint when one is complete on disk.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np

from ..cell import GraspCommand
from ..cell.protocol import objects_left, reset_cell
from ..cell.source import CellSource
from ..data.store import Attempt
from ..errors import UsageError
from ..planner import Planner, PlannerConfig
from ..window import crop_window
from .checkpoints import ConstantModel, initial_card, newest_checkpoint
from .config import LearnConfig, scene_seed

__all__ = ["Collector", "MAX_SCENES_WITHOUT_ATTEMPT"]

MAX_SCENES_WITHOUT_ATTEMPT = 25
"""Scenes in a row without a single attempt after which collecting stops: the cell or its frames are off."""


class Collector:
    """Plays the scenes it is given in the cells of ``cells`` (see the module docstring)."""

    def __init__(self, config: LearnConfig, out: Path, cells: CellSource, threads: int | None = None):
        self.config, self.out, self.cells = config, out, cells
        self.threads = threads
        """Inference threads (None: the runtime's default)."""
        self.model = ConstantModel(initial_card(config, out))
        self.version = 0
        """Attempts the checkpoint in use was trained on (0 also for a ``start_from`` model's)."""
        self.loaded = False
        """Whether a checkpoint is in use; before the first, grasps are uniform random."""
        self.cell = None
        self.planner: Planner | None = None
        """For the cell and model in use (made when either changes)."""
        self.settings = PlannerConfig(mode=config.mode, grasps=1, max_candidates=150, lateral=config.lateral)
        self.scenes_without_attempt = 0
        self.last_rejections: dict[str, int] = {}
        self.last_warnings: list[str] = []
        """Why the planner proposed nothing, the last time it did not."""

    def refresh_model(self) -> None:
        """Switch to the newest complete checkpoint of the run, if it is not the one in use.

        ONNX Runtime when the checkpoint has ``model.onnx`` (inference dominates a plan with torch
        on one thread beside the simulator), else torch.
        """
        from ..model.backend import load_model

        newest = newest_checkpoint(self.out)
        if newest is None or (self.loaded and int(newest.name) == self.version):
            return
        self.model = load_model(newest, "auto", "cpu", threads=self.threads)
        self.version, self.loaded, self.planner = int(newest.name), True, None

    def _current_planner(self) -> Planner:
        if self.planner is None:
            # A cell may plan on another plane than its bin's own (``planning_bin``: a tilted table
            # seen as the camera sees it, binpick.cell.ranges.CellRanges.facing_camera_fraction).
            planning_bin = getattr(self.cell, "planning_bin", None) or self.cell.bin
            self.planner = Planner(self.model, self.cell.gripper, planning_bin, self.settings)
        return self.planner

    def _new_scene(self, episode: int, count: int) -> int:
        """Reset the episode's cell for its scene; returns the number of objects dropped into it."""
        cell = self.cells(episode, scene_seed(self.config, episode))
        if cell is not self.cell:
            self.cell, self.planner = cell, None
        objects = self.config.objects(count, float(np.prod(cell.bin.inner_size)))
        reset_cell(cell, scene_seed(self.config, episode), objects)
        return objects

    def play_scene(self, episode: int, count: int) -> Iterator[Attempt]:
        """Fill the bin for ``episode`` and yield its attempts until it is empty or its attempt limit is reached.

        ``count`` is the number of attempts stored before this scene; the schedule's exploration
        method and temperature follow it as the scene's attempts are yielded.  After
        :data:`MAX_SCENES_WITHOUT_ATTEMPT` scenes in a row without one, a UsageError names the cell
        and why the planner rejected its grasps (a depth unit or bin pose that is off, typically).
        """
        yielded = False
        for attempt in self._scene_attempts(episode, count):
            yielded = True
            yield attempt
        self.scenes_without_attempt = 0 if yielded else self.scenes_without_attempt + 1
        if self.scenes_without_attempt >= MAX_SCENES_WITHOUT_ATTEMPT:
            rejected = ", ".join(f"{n} {why}" for why, n in sorted(self.last_rejections.items())) or "none"
            raise UsageError(
                f"{self.scenes_without_attempt} scenes in a row gave no attempt in the cell "
                f"{getattr(self.cell, 'url', type(self.cell).__name__)}: the last plan rejected {rejected}"
                f"{'; ' + self.last_warnings[0] if self.last_warnings else ''} "
                "(check the cell's depth unit, camera pose and bin with binpick plan on one of its frames)"
            )

    def _scene_attempts(self, episode: int, count: int) -> Iterator[Attempt]:
        config, schedule = self.config, self.config.schedule
        objects = self._new_scene(episode, count)
        policy = config.lateral_policy_for(episode)
        limit = int(objects * config.attempts_per_object) + 3
        step = 0
        while step < limit and objects_left(self.cell):
            self.refresh_model()
            rng = np.random.default_rng([config.seed, count, episode])
            method, params = schedule.selection(count) if self.loaded else ("uniform", {})
            selection = self.settings.selection_with(method, **params)
            result = self._current_planner().plan(self.cell.observe(), rng, selection, lateral_policy=policy)
            step += 1
            if not result.grasps:
                self.last_rejections, self.last_warnings = dict(result.rejections), list(result.warnings)
                return  # nothing graspable: next scene
            grasp = result.grasps[0]
            outcome = self.cell.execute(GraspCommand(grasp.T_world_grasp, grasp.width, grasp.primitive))
            if outcome.unstable:
                continue  # the scene was rebuilt; nothing to learn from this attempt
            yield self._attempt(episode, step, objects, method, params, result, outcome)
            count += 1

    def _attempt(self, episode: int, step: int, objects: int, method: str, params: dict, result, outcome) -> Attempt:
        """The stored record of one executed grasp (the first of ``result``) and its ``outcome``."""
        config, grasp = self.config, result.grasps[0]
        pose, spec, image = grasp.pose_plane, result.image.spec, result.image
        crop_height = crop_window(image.height, spec, pose.x, pose.y, pose.a, config.crop_size)
        crop_color = (
            None
            if image.color is None
            else crop_window(image.color, spec, pose.x, pose.y, pose.a, config.crop_size, fill=0)
        )
        return Attempt(
            scene_id=f"{config.seed}-{episode}",
            scene_seed=scene_seed(config, episode),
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
