"""The statistics that decide: a sign test over the cases where two models differ, and a share's
lower confidence bound (how sure a share measured on few cases is)."""

from __future__ import annotations

import math

__all__ = ["sign_test", "wilson_lower"]


def sign_test(wins: int, losses: int) -> float:
    """Two-sided p-value of ``wins`` against ``losses`` under a fair coin (exact binomial)."""
    n = wins + losses
    if n == 0:
        return 1.0
    tail = sum(math.comb(n, k) for k in range(0, min(wins, losses) + 1)) / (1 << n)  # exact for any n
    return min(1.0, 2.0 * tail)


def wilson_lower(share: float, count: int, z: float = 1.645) -> float:
    """The Wilson score lower bound of a share measured on ``count`` cases (one-sided 95 % at the
    default ``z``); 0 without cases."""
    if count <= 0:
        return 0.0
    z2 = z * z / count
    centre = share + 0.5 * z2
    margin = z * math.sqrt(share * (1.0 - share) / count + 0.25 * z2 / count)
    return max(0.0, (centre - margin) / (1.0 + z2))
