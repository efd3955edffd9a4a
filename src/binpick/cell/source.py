"""Cell sources: where the learning loop gets the cell of each episode.

The loop (:mod:`binpick.learn`) is handed a :class:`CellSource`, a callable from an episode and its
scene seed to the :class:`~binpick.cell.protocol.Cell` to play it in; it never builds a cell
itself.  A source may return the same cell for every episode (a real robot; the simulator's home
cell) or a new one (a randomized simulated cell per episode); the loop resets the cell it gets
with the scene's seed and object count and re-plans for its gripper and bin when the cell changes.
The simulator's source is :class:`binpick.sim.cell_source.SimCellSource`; a user's cell comes
through :class:`FactoryCellSource` (``binpick learn --cell module:function``).

A source is sent to collector processes: it must pickle before its first call.
"""

from __future__ import annotations

import importlib
from typing import Protocol, runtime_checkable

from ..errors import ConfigError
from .protocol import Cell

__all__ = ["CellSource", "FactoryCellSource", "OneCell", "cell_factory"]


@runtime_checkable
class CellSource(Protocol):
    """``source(episode, seed)`` -> the cell to play ``episode`` in (with ``gripper`` and ``bin``)."""

    def __call__(self, episode: int, seed: int) -> Cell: ...


def cell_factory(spec: str):
    """The function named by ``module:function``; ConfigError in one line when it cannot be imported."""
    module_name, _, function = spec.partition(":")
    try:
        factory = getattr(importlib.import_module(module_name), function)
    except (ImportError, AttributeError) as error:
        raise ConfigError(f"cell {spec!r}: cannot import it ({error})") from None
    if not callable(factory):
        raise ConfigError(f"cell {spec!r} is not a function")
    return factory


class FactoryCellSource:
    """The cell that ``module:function`` returns, made on the first call and kept for every episode.

    Pickles by its ``spec`` alone, so each collector process makes its own cell.
    """

    def __init__(self, spec: str):
        if ":" not in spec:
            raise ConfigError(f"cell must be 'module:function', got {spec!r}")
        self.spec = spec
        self._cell: Cell | None = None

    def __call__(self, episode: int, seed: int) -> Cell:
        if self._cell is None:
            self._cell = cell_factory(self.spec)()
        return self._cell

    def __getstate__(self) -> dict:
        return {"spec": self.spec, "_cell": None}


class OneCell:
    """A source that plays every episode in one cell object (in this process only)."""

    def __init__(self, cell: Cell):
        self.cell = cell

    def __call__(self, episode: int, seed: int) -> Cell:
        return self.cell

    def __getstate__(self) -> dict:
        raise TypeError("OneCell holds a live cell and cannot be sent to collector processes (workers = 0 only)")
