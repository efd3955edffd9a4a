"""The planner's settings (:class:`PlannerConfig`): fixed when a planner is made, read-only after.

What varies from one plan to the next (the selection, the lateral policy, points to avoid) is an
argument of :meth:`binpick.planner.Planner.plan`; the settings here are its defaults.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from ..errors import ConfigError
from ..lateral import ControllerMode, LateralConfig
from ..lateral.config import LATERAL_POLICIES
from ..model.selection import Selection

__all__ = ["PlannerConfig"]


@dataclass(frozen=True)
class PlannerConfig:
    """Settings of the planner (the network's own settings come from its model card)."""

    mode: str = "6dof"
    """``6dof`` or ``planar`` (see the module docstring)."""
    selection: str = "greedy"
    """The default selection method (:mod:`binpick.model.selection`); a call to
    :meth:`~binpick.planner.Planner.plan` may pass its own (:class:`~binpick.model.selection.Selection`)."""
    temperature: float = 0.1
    epsilon: float = 0.1
    top_k: int = 5
    grasps: int = 5
    """How many accepted grasps to return (ranked)."""
    max_candidates: int = 2000
    """How many candidates the controller may examine before giving up.  In dense clutter most of
    the top-rated ones are rejected (mostly ``too_shallow``, docs/controller.md)."""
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
    ones are then re-ranked by their new rewards (its cost: docs/performance.md)."""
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
    """The default of how b and c are chosen (a call to ``plan`` may pass its own): ``model-based``
    (the controller, the paper's method) or ``learned`` (a model that rates lateral variants,
    :attr:`ModelCard.lateral_variants`: each planar grasp takes the variant the network rates
    best, clipped into the collision-free intervals as the controller's own angles are).  A
    learned-lateral model planned ``model-based`` uses only its first variant, the controller's."""
    lateral_margin: float = 0.0
    """With ``lateral_policy="learned"``: how much higher than the model-based variant's an other
    variant must be rated to be taken, in reward (the order of candidates subtracts it from every
    other variant's rating; returned grasps keep their own rewards).  0: the best-rated variant."""

    shallow_depth: float = 0.005
    """Where no candidate passes every check, adapt the too-shallow ones again with this
    ``min_grasp_depth`` [m] and return those that pass, marked ``relaxed: "too_shallow"``
    (0: no second pass).  Where objects press against each other a finger lands on a neighbour
    and every candidate can fail a 10 mm depth that 5 mm would grasp.  On by default from 0.4
    (its paired comparison: docs/experiments.md, "A second pass at 5 mm")."""
    widest_penalty: float = 0.0
    """Subtracted from the rewards of the gripper's widest opening before candidates are ordered
    (returned grasps keep their own rewards); 0: none.  A wide opening encloses a neighbour more
    often, and a model trained while a double pick counted as a success rates it too high."""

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
        if not 0 <= self.shallow_depth <= 0.05:
            raise ConfigError(f"shallow_depth must lie in [0, 0.05] m, got {self.shallow_depth}")
        for name in ("lateral_margin", "widest_penalty"):
            if not 0 <= getattr(self, name) <= 1:
                raise ConfigError(f"{name} must lie in [0, 1], got {getattr(self, name)}")
        if self.lateral_policy not in LATERAL_POLICIES:
            raise ConfigError(
                f"lateral_policy must be one of {', '.join(LATERAL_POLICIES)}, got {self.lateral_policy!r}"
            )
        Selection(self.selection, self.temperature, self.epsilon, self.top_k)  # an unknown method fails here

    @property
    def default_selection(self) -> Selection:
        """The selection of a plan that names none."""
        return Selection(self.selection, self.temperature, self.epsilon, self.top_k)

    def selection_with(self, method: str, **params) -> Selection:
        """:attr:`default_selection` with another ``method`` and parameters (e.g. a schedule's
        ``("boltzmann", {"temperature": 0.05})``)."""
        return replace(self.default_selection, method=method, **params)
