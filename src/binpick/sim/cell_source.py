"""The simulator as the learning loop's cell source: the home cell, or a randomized cell per episode.

:class:`SimCellSource` is a :class:`~binpick.cell.source.CellSource`: ``source(episode, seed)``
returns the :class:`~binpick.sim.world.SimCell` to play ``episode`` in.  Without ``ranges`` that
is one cell (the given gripper, the default bin and camera) kept for every episode; with them, a
new cell per episode drawn from the ranges (:func:`~binpick.sim.randomize.draw_cell`) with a
generator seeded by the run's seed and the episode, so a resumed run draws the same cells.  The
loop then resets the cell with the scene's seed and object count.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..cell.ranges import CellRanges
from ..errors import ConfigError
from ..gripper import Gripper
from .objects import HELD_OUT_SETS
from .randomize import draw_cell
from .scene import DepthNoise, SimConfig
from .world import SimCell

__all__ = ["SimCellSource"]


@dataclass(frozen=True)
class SimCellSource:
    """Simulated training cells (see the module docstring)."""

    object_set: str = "train"
    """Object set name or folder (:func:`binpick.sim.objects.object_set`)."""
    gripper: Gripper = field(default_factory=Gripper)
    """The home cell's gripper (a randomized cell draws its own)."""
    noise: bool = True
    """Depth noise on the camera's frames."""
    ranges: CellRanges | None = None
    """Draw a cell per episode from these; None: the home cell for every episode."""
    run_seed: int = 0
    """The learning run's seed (with the episode, it seeds each randomized cell's draw)."""

    def __post_init__(self) -> None:
        if set(self.object_set.split("+")) & set(HELD_OUT_SETS):
            raise ConfigError(f"object set {self.object_set!r} is held out for evaluation; train on another")

    def __call__(self, episode: int, seed: int) -> SimCell:
        cell = self.__dict__.get("_cell")
        if cell is not None and self.ranges is None:
            return cell
        if cell is not None:
            cell.close()
        if self.ranges is None:
            config = SimConfig(gripper=self.gripper, noise=DepthNoise(enabled=self.noise))
        else:
            config = draw_cell(self.ranges, np.random.default_rng([self.run_seed, episode, 31]))
        cell = SimCell(config, self.object_set, count=0, seed=seed)
        if self.ranges is not None and self._faces_camera(config, episode):
            cell.planning_bin = cell.bin.facing_camera(cell.camera.camera.T_world_cam)
        object.__setattr__(self, "_cell", cell)  # the cell in use is state, not a setting
        return cell

    def _faces_camera(self, config: SimConfig, episode: int) -> bool:
        """Whether ``episode``'s cell, a table under a tilted camera, is planned on the plane square
        to the camera's axis (drawn apart from the cell, so that the cells drawn stay as they were)."""
        share = self.ranges.facing_camera_fraction
        if share <= 0.0 or config.bin.wall_height > 0 or config.camera_tilt <= 0.0:
            return False
        return bool(np.random.default_rng([self.run_seed, episode, 37]).random() < share)

    def __getstate__(self) -> dict:
        return {k: v for k, v in self.__dict__.items() if k != "_cell"}
