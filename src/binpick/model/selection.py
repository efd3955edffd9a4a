"""Selection functions sigma (paper III-D, III-E): which planar grasps to try, in which order.

Every function takes rewards (any shape, flattened here) in [0, 1], an optional boolean mask of
allowed cells (same shape), an explicit ``np.random.Generator``, and returns flat indices in the
order in which the planner should try them (the planner takes the first that passes the checks).
Disallowed cells never appear.

- ``greedy``: descending reward (inference).
- ``top_k``: a random order of the k best, then the rest greedily (paper: one of the best 5 after a
  failed grasp).
- ``boltzmann``: sampling without replacement with probability proportional to exp(r / T), via the
  Gumbel-top-k trick (exploration; T lowered over training).
- ``epsilon_greedy``: with probability epsilon a uniformly random order, else greedy (paper, end of
  training: epsilon = 0.1).
- ``uniform``: a uniformly random order (the first exploration phase).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError

__all__ = ["select", "Selection", "METHODS", "non_maximum_suppression", "near_any"]

METHODS = ("greedy", "top_k", "boltzmann", "epsilon_greedy", "uniform")


@dataclass(frozen=True)
class Selection:
    """How one plan orders its candidates: a method of :data:`METHODS` and its parameters."""

    method: str = "greedy"
    temperature: float = 0.1
    """``boltzmann``: T of exp(r / T)."""
    epsilon: float = 0.1
    """``epsilon_greedy``: the chance of a uniformly random order."""
    top_k: int = 5
    """``top_k``: how many of the best are shuffled."""

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ConfigError(f"unknown selection method {self.method!r}; choose one of {', '.join(METHODS)}")

    def order(self, rewards: np.ndarray, rng: np.random.Generator, mask: np.ndarray | None, count: int) -> np.ndarray:
        """Flat indices of ``rewards`` (at most ``count``) in the order to try them (:func:`select`)."""
        return select(rewards, self.method, rng, mask, count, self.temperature, self.epsilon, self.top_k)


def _allowed(rewards: np.ndarray, mask: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    flat = np.asarray(rewards, dtype=np.float64).ravel()
    if mask is None:
        index = np.arange(flat.size)
    else:
        mask = np.asarray(mask, dtype=bool)
        if mask.shape != np.shape(rewards):
            raise ValueError(f"mask shape {mask.shape} differs from rewards shape {np.shape(rewards)}")
        index = np.flatnonzero(mask.ravel())
    values = flat[index]
    if not np.all(np.isfinite(values)):
        raise ValueError("rewards contain NaN or inf")
    return index, values


def _descending(keys: np.ndarray, count: int) -> np.ndarray:
    """Positions of the ``count`` largest ``keys`` (n,) float64, largest first, ties in position order.

    Exactly the first ``count`` of a stable ``argsort(-keys)``, but a partition finds them, so only
    those are sorted (the planner asks for 2,000 of up to ~10^5 cells).
    """
    if count >= keys.size:
        return np.argsort(-keys, kind="stable")
    threshold = np.partition(keys, keys.size - count)[keys.size - count]  # the count-th largest key
    above = np.flatnonzero(keys > threshold)
    tied = np.flatnonzero(keys == threshold)[: count - above.size]  # the earliest of the tied ones
    chosen = np.sort(np.concatenate([above, tied]))  # position order, which the stable sort keeps for ties
    return chosen[np.argsort(-keys[chosen], kind="stable")]


def select(
    rewards: np.ndarray,
    method: str,
    rng: np.random.Generator,
    mask: np.ndarray | None = None,
    count: int | None = None,
    temperature: float = 0.1,
    epsilon: float = 0.1,
    k: int = 5,
) -> np.ndarray:
    """Flat indices (at most ``count``) in the order to try them (see the module docstring)."""
    index, values = _allowed(rewards, mask)
    count = index.size if count is None else min(count, index.size)
    if method == "greedy":
        order = _descending(values, count)
    elif method == "top_k":
        greedy = _descending(values, max(count, k))
        head = rng.permutation(greedy[:k])
        order = np.concatenate([head, greedy[k:]])
    elif method == "boltzmann":
        if not temperature > 0:
            raise ValueError(f"temperature must be positive, got {temperature}")
        gumbel = -np.log(-np.log(rng.uniform(1e-12, 1.0, values.size)))
        order = _descending(values / temperature + gumbel, count)
    elif method == "epsilon_greedy":
        if not 0 <= epsilon <= 1:
            raise ValueError(f"epsilon must lie in [0, 1], got {epsilon}")
        order = rng.permutation(values.size) if rng.random() < epsilon else _descending(values, count)
    elif method == "uniform":
        order = rng.permutation(values.size)
    else:
        raise ValueError(f"unknown selection method {method!r}; choose one of {METHODS}")
    return index[order[:count]]


def near_any(point, points, radius: float) -> bool:
    """True if ``point`` (x, y) [m] lies within ``radius`` of any of ``points`` [(x, y), ...]."""
    return any(math.hypot(point[0] - px, point[1] - py) <= radius for px, py in points)


def non_maximum_suppression(
    order: np.ndarray, positions: np.ndarray, radius: float, count: int | None = None
) -> np.ndarray:
    """Keep candidates (in ``order``) farther than ``radius`` [m] from every earlier kept one.

    ``positions`` (len(order), 2) are the candidates' plane coordinates (x, y) [m].  (The planner
    applies the same rule lazily, to accepted grasps only, via :func:`near_any`.)
    """
    positions = np.asarray(positions, dtype=float)
    kept: list[int] = []
    for i in range(len(order)):
        if not near_any(positions[i], [positions[j] for j in kept], radius):
            kept.append(i)
            if count is not None and len(kept) >= count:
                break
    return np.asarray(order)[kept]
