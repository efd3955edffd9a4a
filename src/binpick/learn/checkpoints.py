"""A run's checkpoints: where they are, the card a run's models carry, the stand-in before the first.

``checkpoints/NNNNNN/`` holds the network retrained after NNNNNN attempts (safetensors, ONNX and
its card, :mod:`binpick.model.checkpoint`); a folder counts once its ``model.json`` is there
(checkpoints are written to a temporary folder and renamed, :func:`binpick.learn.retrain.retrain`).
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from .. import config as config_io
from ..cell.ranges import one_cell_ranges
from ..model.checkpoint import ModelCard
from ..workspace import Bin
from .config import LearnConfig, card_widths, home_gripper

__all__ = ["newest_checkpoint", "start_checkpoint", "initial_card", "model_based_card", "ConstantModel"]


def newest_checkpoint(run: Path) -> Path | None:
    """The complete checkpoint folder of ``run`` trained on the most attempts (None before the first)."""
    candidates = sorted(p for p in (Path(run) / "checkpoints").glob("[0-9]" * 6) if (p / "model.json").is_file())
    return candidates[-1] if candidates else None


def start_checkpoint(run: Path) -> Path | None:
    """The checkpoint a ``start_from`` run began with (its card says ``started_from``), or None."""
    from ..model.checkpoint import read_card

    for folder in sorted(p for p in (Path(run) / "checkpoints").glob("[0-9]" * 6) if (p / "model.json").is_file()):
        provenance = read_card(folder).provenance
        if isinstance(provenance, dict) and "started_from" in provenance and "train" not in provenance:
            return folder
    return None


def initial_card(config: LearnConfig, out: Path) -> ModelCard:
    """The card of the run's models: its network, inputs, openings, lateral variants and provenance."""
    return replace(model_based_card(config, out), network=config.network, lateral_variants=config.lateral_variants)


def model_based_card(config: LearnConfig, out: Path) -> ModelCard:
    """The card of ``config`` without lateral variants (what a ``start_from`` run's model had)."""
    primitives = len(card_widths(config))
    return ModelCard(
        replace(config.network, primitives=primitives),
        config.inputs,
        320.0,
        config.network.receptive_field,
        config.rotations,
        card_widths(config),
        config.mode,
        {
            "command": f"binpick learn --out {out}",
            "object_set": config.object_set,
            "controller": config_io.to_dict(config.lateral),
            **_cells(config),
        },
    )


def _cells(config: LearnConfig) -> dict:
    """The card's ``cells``: the randomized ranges, or for the simulator's home cell that one cell
    (gripper and bin; its camera is the simulator's and not known here, so it is not recorded); a
    user's cell (``config.cell``) records nothing."""
    if config.cells is not None:
        return {"cells": config_io.to_dict(config.cells)}
    if config.cell is None:
        return {"cells": one_cell_ranges(home_gripper(config), Bin())}
    return {}


class ConstantModel:
    """Rewards 0.5 everywhere, with a real network's output geometry (before the first model)."""

    def __init__(self, card: ModelCard):
        self.card = card

    def rewards(self, batch: np.ndarray) -> np.ndarray:
        """(N, M, H', W') float32 0.5 for a batch (N, C, H, W) of any image size."""
        rows, cols = (self.card.network.output_size(side) for side in batch.shape[-2:])
        return np.full((batch.shape[0], self.card.network.primitives, rows, cols), 0.5, dtype=np.float32)
