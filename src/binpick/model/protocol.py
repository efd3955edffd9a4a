"""What the planner asks of a reward model: the written protocol of a grasp rater.

Anything that rates planar grasps can plan: a trained network (:class:`binpick.model.backend.RewardModel`,
torch or ONNX Runtime), the model-free :class:`binpick.model.heuristic.HeightHeuristic`, the
learning loop's stand-in before its first checkpoint, or a user's own.  A rater has a card
(:class:`binpick.model.checkpoint.ModelCard`: openings, rotations, resolution, receptive field
and stride, what it was trained with) and rates a batch of rotated input images.  Two optional
capabilities make planning faster; the planner checks for them with ``isinstance``:

- :class:`SparseGraspRater`: ``split`` (a split network, :mod:`binpick.model.sparse`, or None)
  and ``cell_rewards``: rate only the output cells that can be candidates;
- :class:`ParallelGraspRater`: ``map``: run independent pieces of work concurrently.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np

from .checkpoint import ModelCard

__all__ = ["GraspRater", "SparseGraspRater", "ParallelGraspRater"]


@runtime_checkable
class GraspRater(Protocol):
    """Rates planar grasps (see the module docstring)."""

    card: ModelCard

    def rewards(self, batch: np.ndarray) -> np.ndarray:
        """(N, M, H', W') float32 rewards in [0, 1] of a batch (N, C, H, W) float32 of rotated
        network inputs (:func:`binpick.model.inputs.network_input`): M = ``card.network.primitives``
        output channels, H' = ``card.network.output_size(H)``."""
        ...


@runtime_checkable
class SparseGraspRater(GraspRater, Protocol):
    """A rater that can rate chosen output cells only (through a split network)."""

    split: Any
    """The split network (``hidden_layers`` and a call on a window and gather indices), or None."""

    def cell_rewards(self, window: np.ndarray, indices: list[np.ndarray]) -> np.ndarray:
        """(n, M) float32 rewards at the cells the gather ``indices`` name in ``window``."""
        ...


@runtime_checkable
class ParallelGraspRater(GraspRater, Protocol):
    """A rater that runs independent calls concurrently (several inference sessions)."""

    def map(self, function, items) -> list:
        """``[function(item) for item in items]``, possibly concurrently."""
        ...
