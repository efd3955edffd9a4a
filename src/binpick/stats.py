"""The paired tests that decide between two models: a sign test over the cases where they differ."""

from __future__ import annotations

import math

__all__ = ["sign_test"]


def sign_test(wins: int, losses: int) -> float:
    """Two-sided p-value of ``wins`` against ``losses`` under a fair coin (exact binomial)."""
    n = wins + losses
    if n == 0:
        return 1.0
    tail = sum(math.comb(n, k) for k in range(0, min(wins, losses) + 1)) / (1 << n)  # exact for any n
    return min(1.0, 2.0 * tail)
