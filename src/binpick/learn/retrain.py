"""Retraining during a run: the network trained on the attempts stored so far, written as the next checkpoint."""

from __future__ import annotations

import os
import shutil
from dataclasses import replace
from pathlib import Path

from ..data.store import AttemptStore
from ..model.checkpoint import load_checkpoint, save_checkpoint
from .checkpoints import initial_card, newest_checkpoint, start_checkpoint
from .config import LearnConfig
from .train import train_network
from .windows import windows_from_attempts

__all__ = ["retrain"]


def retrain(out: Path, config: LearnConfig, attempts: int, threads: int = 0, log=None) -> Path:
    """Train on the first ``attempts`` stored attempts, warm-started from the newest checkpoint.

    Writes ``checkpoints/{attempts:06d}`` (via a temporary folder, renamed when complete) with the
    training report in its card's provenance; returns the folder.  With ``train.prior_weight`` the
    network is kept close to the run's start checkpoint (:func:`~binpick.learn.checkpoints.start_checkpoint`).
    """
    import torch

    if threads:
        torch.set_num_threads(threads)
    previous = newest_checkpoint(out)
    network, card = load_checkpoint(previous) if previous is not None else (None, initial_card(config, out))
    with AttemptStore(out / "attempts.sqlite", readonly=True) as store:
        stored = store.attempts(end=attempts)
    windows = windows_from_attempts(stored, card.window_size, config.inputs, card.lateral_variants)
    start = start_checkpoint(out) if config.train.prior_weight > 0 else None
    prior = load_checkpoint(start)[0] if start is not None else None  # what the run began with, frozen
    settings = replace(config.train, seed=config.train.seed + attempts)
    network, report = train_network(windows, config.network, settings, network, log=log, prior=prior)
    folder = out / "checkpoints" / f"{attempts:06d}"
    partial = out / "checkpoints" / f".partial-{attempts:06d}-{os.getpid()}"
    shutil.rmtree(partial, ignore_errors=True)
    card = replace(card, provenance={**card.provenance, "attempts": attempts, "train": report})
    save_checkpoint(partial, network, card)
    from ..model.backend import write_onnx

    write_onnx(network, card, partial)
    shutil.rmtree(folder, ignore_errors=True)
    os.replace(partial, folder)
    return folder
