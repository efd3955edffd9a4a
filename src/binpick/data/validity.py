"""What makes an attempt fit to store and learn from: the checks of ``AttemptStore.add`` and ``validate``."""

from __future__ import annotations

import numpy as np

from ..cell.protocol import COLLISION_KINDS

__all__ = ["attempt_problem", "FINITE_COLUMNS", "MAX_PRIMITIVES", "MODES"]

FINITE_COLUMNS = ("x", "y", "a", "z", "b", "c", "final_width")
"""Columns that must hold a finite number (SQLite stores NaN as NULL)."""
MAX_PRIMITIVES = 64
"""A store without its run's config: primitive indices are checked against this bound only."""


MODES = ("6dof", "planar")
"""The controller modes an attempt may be collected in."""


def attempt_problem(attempt) -> str | None:
    """What makes ``attempt`` unfit to store and learn from (None: nothing); :meth:`AttemptStore.add`
    refuses such an attempt, :meth:`AttemptStore.validate` names rows written otherwise."""
    if attempt.reward not in (0, 1) or isinstance(attempt.reward, float):
        return f"reward must be 0 or 1, got {attempt.reward!r}"
    for name in FINITE_COLUMNS:
        value = getattr(attempt, name)
        if not isinstance(value, (int, float, np.floating, np.integer)) or not np.isfinite(value):
            return f"{name} must be a finite number, got {value!r}"
    if not isinstance(attempt.primitive, (int, np.integer)) or not 0 <= attempt.primitive < MAX_PRIMITIVES:
        return f"primitive must be a whole number in [0, {MAX_PRIMITIVES}), got {attempt.primitive!r}"
    if any(kind not in COLLISION_KINDS for kind in attempt.collisions) or isinstance(attempt.collisions, str):
        return f"collisions must be a list of {COLLISION_KINDS}, got {attempt.collisions!r}"
    if attempt.mode not in MODES:
        return f"mode must be 6dof or planar, got {attempt.mode!r}"
    return None
