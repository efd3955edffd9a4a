"""The cell interface: what a bin-picking cell offers, simulated or real.

The learning loop and the benchmarks talk to a :class:`Cell` only, so they run unchanged against
the MuJoCo world (:class:`binpick.sim.world.SimCell`) or against a real robot and camera that
implement these three methods.  Everything here is NumPy-level: no simulator, no torch.

A real cell implements:

- ``observe()``: take an RGBD frame of the pick bin.  Return an :class:`~binpick.frame.RGBDFrame`
  with the camera's intrinsics and ``T_world_cam`` (hand-eye calibration x robot pose for an
  eye-in-hand camera).
- ``execute(command)``: run the grasp primitive of the paper (steps 4-6): move to the pre-grasp
  pose on the approach axis, pre-shape the gripper to ``command.width``, approach along the
  grasp's -z until the target pose or a contact force, retract ``retract`` metres, close, lift,
  move above the filing bin, judge success from the gripper (still holding) and release.  Return a
  :class:`GraspOutcome`.
- ``reset(seed)``: refill or swap the bins and start a new episode; return the number of objects
  in the pick bin (None if unknown).

It may also offer ``remaining()``: how many objects are still in the pick bin (the simulator
knows; a real cell may count with a scale or not at all).  Episodes then end when it reaches 0.

To learn on it (``binpick learn --cell module:function``, or a cell source, :mod:`binpick.cell.source`), a cell
also offers ``gripper`` (:class:`~binpick.gripper.Gripper`) and ``bin``
(:class:`~binpick.workspace.Bin` with ``T_world_bin``) as attributes: what the planner plans with;
an optional ``planning_bin`` (a ``Bin``, or None) plans on another plane than the bin's own.
What the loop relies on:

- ``reset(seed, count)`` (or ``reset(seed)``) is called once per scene with the loop's scene seed
  (10,000,000 + 100,000 x run seed + episode) and the curriculum's object count; a real cell may
  ignore both, a simulated one should build the scene from them (the attempt store records the seed).
- ``observe()`` returns depth in metres along the optical axis (NaN where unknown) and
  ``T_world_cam`` in the same world frame as ``bin.T_world_bin``; it must not move the objects.
- ``execute(command)`` returns after the gripper has released whatever it held outside the pick
  bin; ``reward`` is 1 only for an object held after the lift.  ``unstable=True`` discards the
  attempt (nothing is learned from it).  Exceptions end the run (the store keeps every attempt
  before them; the same command resumes).

A cell in another process or on another machine: :mod:`binpick.cell.remote`.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from ..errors import ConfigError
from ..frame import RGBDFrame
from ..geometry import Pose, as_transform

__all__ = ["GraspCommand", "GraspOutcome", "Cell", "COLLISION_KINDS", "reset_cell", "objects_left"]

COLLISION_KINDS = ("wall", "floor", "object", "table")
"""What the gripper can touch on its way in, as reported in ``GraspOutcome.collisions``."""


@dataclass(frozen=True, eq=False)
class GraspCommand:
    """One grasp to execute.

    Attributes
    ----------
    T_world_grasp
        (4, 4) float64 pose of the grasp frame (TCP between the fingertips, jaws along x, palm
        towards +z; see :mod:`binpick.geometry`) in the world.
    width
        Pre-shaped opening d_m between the jaws [m].
    primitive
        Index of the primitive (for the record).
    """

    T_world_grasp: np.ndarray
    width: float
    primitive: int = 0

    def __post_init__(self) -> None:
        transform = as_transform(self.T_world_grasp, "T_world_grasp").copy()
        transform.setflags(write=False)
        object.__setattr__(self, "T_world_grasp", transform)
        if not self.width > 0:
            raise ConfigError(f"grasp width must be positive, got {self.width}")

    @classmethod
    def from_pose(cls, pose: Pose, width: float, primitive: int = 0) -> "GraspCommand":
        """From a grasp pose (x, y, z, a, b, c) expressed in the world frame."""
        return cls(pose.to_matrix(), width, primitive)

    @property
    def approach(self) -> np.ndarray:
        """(3,) unit approach direction in the world: -z of the grasp frame."""
        return -self.T_world_grasp[:3, 2]


@dataclass(frozen=True)
class GraspOutcome:
    """What happened when a grasp was executed.

    Attributes
    ----------
    reward
        1 if an object was held stably above the filing bin, else 0 (paper eq. 1).
    final_width
        Opening between the jaws after closing and lifting [m] (the auxiliary task's target).
    object_id
        Identifier of the object taken, or None.
    collisions
        Kinds of things (:data:`COLLISION_KINDS`) that the palm or the fingers' outer faces touched
        on the way in, before closing.
    stop_height
        How far short of the commanded TCP the approach stopped on a contact force [m] (0 if it
        reached the target).
    unstable
        The physics went unstable (NaN state, objects flung out, unresolved interpenetration);
        the attempt does not count as a grasp result and the scene was reset.
    duration
        Wall time of the attempt [s].
    objects_lifted
        See the field.
    """

    reward: int
    final_width: float
    object_id: str | None = None
    collisions: tuple[str, ...] = ()
    stop_height: float = 0.0
    unstable: bool = False
    duration: float = 0.0
    objects_lifted: int | None = None
    """How many objects the gripper carried out of the pick bin (None: the cell cannot tell); more
    than one is a double pick."""
    details: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        """A cell's reply is checked before anything stores or learns from it: one line naming the field."""
        if self.reward not in (0, 1) or isinstance(self.reward, bool):
            raise ConfigError(f"a grasp outcome's reward must be 0 or 1, got {self.reward!r}")
        for name in ("final_width", "stop_height", "duration"):
            value = getattr(self, name)
            if not isinstance(value, numbers.Real) or isinstance(value, bool) or not math.isfinite(value) or value < 0:
                raise ConfigError(f"a grasp outcome's {name} must be a finite number >= 0, got {value!r}")
        if not isinstance(self.collisions, tuple) or any(kind not in COLLISION_KINDS for kind in self.collisions):
            raise ConfigError(
                f"a grasp outcome's collisions must be a tuple of {COLLISION_KINDS}, got {self.collisions!r}"
            )
        lifted = self.objects_lifted
        if lifted is not None and (not isinstance(lifted, numbers.Integral) or isinstance(lifted, bool) or lifted < 0):
            raise ConfigError(
                f"a grasp outcome's objects_lifted must be a whole number >= 0, got {self.objects_lifted!r}"
            )
        if not isinstance(self.unstable, (bool, np.bool_)):
            raise ConfigError(f"a grasp outcome's unstable must be true or false, got {self.unstable!r}")

    @property
    def double_pick(self) -> bool:
        """Whether the grasp carried more than one object out of the pick bin."""
        return (self.objects_lifted or 0) > 1


@runtime_checkable
class Cell(Protocol):
    """A bin-picking cell (see the module docstring)."""

    def observe(self) -> RGBDFrame: ...

    def execute(self, command: GraspCommand) -> GraspOutcome: ...

    def reset(self, seed: int | None = None) -> int | None: ...


def reset_cell(cell: Cell, seed: int, count: int) -> int | None:
    """``cell.reset(seed, count)``, or ``cell.reset(seed)`` for a cell that cannot choose the object
    count (a real one); returns the number of objects in the pick bin (None if unknown)."""
    try:
        return cell.reset(seed, count)
    except TypeError:
        return cell.reset(seed)


def objects_left(cell: Cell) -> bool:
    """Whether the pick bin still holds something (True where the cell cannot tell: no ``remaining()``)."""
    remaining = cell.remaining() if hasattr(cell, "remaining") else None
    return remaining is None or remaining > 0
