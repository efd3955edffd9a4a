"""Held-out simulated cells as a user's cell for ``binpick learn --cell``: adapting a model in a cell it never saw.

``binpick learn --config experiments/learn_adapt_tray.json`` (with ``experiments`` on ``PYTHONPATH``)
fine-tunes in the held-out tray cell (:mod:`binpick.eval.cells`: its own bin, camera, noise and
narrow gripper) on the procedural ``train`` objects; ``binpick compare`` then measures the
checkpoints on ``held-out-20-of-30`` (its ``test`` objects; odd seeds are the tray, even ones the
tote, which the run never saw).
"""

from __future__ import annotations

from binpick.eval.cells import held_out_cell
from binpick.sim.world import SimCell


def tray() -> SimCell:
    """The held-out tray cell with the procedural training objects (the loop drops each scene's)."""
    return SimCell(held_out_cell("tray"), "train", count=0, seed=0)
