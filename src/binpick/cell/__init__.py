"""A bin-picking cell, simulated or real: the protocol, the ranges cells are drawn from, sources, a remote cell.

- :mod:`~binpick.cell.protocol`: the :class:`Cell` protocol (observe / execute / reset) and the
  grasp command and outcome it exchanges;
- :mod:`~binpick.cell.ranges`: :class:`CellRanges`, the ranges of randomized cells (what a model
  was trained over), and :mod:`~binpick.cell.coverage`, whether a cell lies inside them;
- :mod:`~binpick.cell.source`: :class:`CellSource`, where the learning loop gets each episode's cell;
- :mod:`~binpick.cell.remote`: a cell in another process or on another machine, over HTTP.

NumPy-level: no simulator, no torch.
"""

from .protocol import COLLISION_KINDS, Cell, GraspCommand, GraspOutcome

__all__ = ["Cell", "GraspCommand", "GraspOutcome", "COLLISION_KINDS"]
