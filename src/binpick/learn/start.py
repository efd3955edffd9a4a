"""A run that begins from another: a finished run's attempts and newest checkpoint, or a model.

See :attr:`binpick.learn.config.LearnConfig.start_from`.  The model's output channels are repeated
per lateral variant of the new run (:func:`binpick.model.network.with_lateral_variants`); a model
of other openings (one gripper's, beginning a run over randomized cells) starts each of the run's
openings from its nearest (:func:`binpick.model.network.with_openings`).
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from ..data.store import AttemptStore
from ..errors import ConfigError
from ..model.checkpoint import load_checkpoint, save_checkpoint
from .checkpoints import initial_card, model_based_card, newest_checkpoint
from .run import Run

__all__ = ["start_from", "start_point"]


def start_from(run: Run, source: str) -> None:
    """Begin ``run`` from ``source`` (see :attr:`LearnConfig.start_from`): copy a run folder's
    attempts up to its newest checkpoint, and write that checkpoint, or a model's, grown to the
    run's lateral variants, as the run's first."""
    from ..model.backend import write_onnx
    from ..model.network import with_lateral_variants, with_openings
    from ..pretrained import SHIPPED

    checkpoint, attempts = start_point(source)
    network, card = load_checkpoint(checkpoint)
    expected = model_based_card(run.config, run.out)
    if card.lateral_variants or card.network.layers != expected.network.layers or card.inputs != expected.inputs:
        raise ConfigError(
            f"start_from {checkpoint}: its model is not a model-based one of this run's network and inputs"
        )
    if card.primitive_widths != expected.primitive_widths:
        if attempts:  # they were executed with the other openings: their primitive indices mean those
            raise ConfigError(f"start_from {checkpoint}: a run of other openings; begin from its model instead")
        network = with_openings(network, card.primitive_widths, expected.primitive_widths)
        run.log(f"openings {card.primitive_widths} -> {expected.primitive_widths}: each from the nearest")
    for attempt in attempts:
        run.store.add(replace(attempt, id=None))
    run.log(f"started from {checkpoint}: {len(attempts)} attempts copied")
    run.restart_clock()
    grown = with_lateral_variants(network, max(1, len(run.config.lateral_variants)))
    card = initial_card(run.config, run.out)
    started_from = source if source in SHIPPED else str(checkpoint)  # a shipped model by its name, not its path
    card = replace(card, provenance={**card.provenance, "started_from": started_from})
    folder = run.out / "checkpoints" / f"{len(attempts):06d}"
    save_checkpoint(folder, grown, card)
    write_onnx(grown, card, folder)


def start_point(source: str) -> tuple[Path, list]:
    """The checkpoint folder a run begins from and the attempts it was trained on (none for a model)."""
    from ..pretrained import model_folder

    folder = Path(source)
    if (folder / "attempts.sqlite").is_file():
        checkpoint = newest_checkpoint(folder)
        if checkpoint is None:
            raise ConfigError(f"start_from {folder}: a run folder without a checkpoint")
        with AttemptStore(folder / "attempts.sqlite", readonly=True) as store:
            return checkpoint, store.attempts(end=int(checkpoint.name))
    checkpoint = model_folder(source)
    if not (checkpoint / "model.json").is_file():
        raise ConfigError(
            f"start_from {source}: neither a run folder with attempts nor a model (shipped name or checkpoint)"
        )
    return checkpoint, []
