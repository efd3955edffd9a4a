"""What a run that began from a model ships: an adapted checkpoint only where it ranks no worse than its start.

A checkpoint has never trained on the attempts of the run's validation scenes (training holds out
the same scenes every time, by a stable hash of their id: :func:`~binpick.learn.windows.split_by_scene`),
nor on the attempts stored after it.  Those attempts are *fresh* to it and to the run's start
model alike.  Both rate them (the executed primitive's reward, as training does), so the two are
compared paired, on the same attempts: each one's ranking AUC (how well it puts successes above
failures: the planner executes the best-rated grasp, so ranking is what matters), binary
cross-entropy, and the share of attempts on which the checkpoint's loss is the lower (with a
two-sided sign test).  The run ships the newest checkpoint judged on at least :data:`MIN_FRESH`
fresh attempts whose AUC there is not below the start's; where none is, the start model.

This measures ratings of attempts the run itself chose, not grasp rate in the cell: a paired
benchmark (``binpick compare``) is the figure to report.  It is a weak check: on a few hundred
attempts an AUC has a standard error of about 0.03 (docs/experiments.md, "Adapting in a held-out
cell", where a cross-entropy rule shipped a checkpoint the benchmark found worse).
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from ..data.store import AttemptStore
from ..model.checkpoint import load_checkpoint
from ..stats import sign_test
from .checkpoints import start_checkpoint
from .config import LearnConfig
from .train import executed_rewards, ranking_auc
from .windows import split_by_scene, windows_from_attempts

__all__ = ["MIN_FRESH", "FreshCheck", "fresh_checks", "ship"]

MIN_FRESH = 50
"""Fresh attempts a checkpoint needs before it is judged."""


@dataclass(frozen=True)
class FreshCheck:
    """One checkpoint against the start model on the attempts fresh to both."""

    checkpoint: str
    fresh: int
    """Fresh attempts: the validation scenes' and those stored after the checkpoint."""
    after: int
    """Of them, attempts stored after the checkpoint."""
    bce: float
    start_bce: float
    auc: float
    start_auc: float
    lower_loss_share: float
    """Share of the fresh attempts on which the checkpoint's loss is below the start's."""
    sign_test_p: float

    @property
    def no_worse(self) -> bool:
        """It ranks the fresh attempts at least as well as the start (False where an AUC is undefined)."""
        return bool(self.auc >= self.start_auc)


def fresh_checks(run: Path, config: LearnConfig, min_fresh: int = MIN_FRESH) -> list[FreshCheck]:
    """Every retrained checkpoint of ``run`` with at least ``min_fresh`` fresh attempts, oldest first."""
    start = start_checkpoint(run)
    if start is None:
        return []
    prior, card = load_checkpoint(start)
    folders = sorted(p for p in (run / "checkpoints").glob("[0-9]" * 6) if (p / "model.json").is_file())
    with AttemptStore(run / "attempts.sqlite", readonly=True) as store:
        attempts = [a for a in store.attempts() if a.crop_height is not None]
    held_out = np.zeros(len(attempts), bool)
    held_out[split_by_scene(np.array([a.scene_id for a in attempts]), config.train.validation)[1]] = True
    ids = np.array([a.id for a in attempts])
    checks = []
    for folder in (p for p in folders if p != start):
        fresh = np.flatnonzero(held_out | (ids > int(folder.name)))
        if len(fresh) < min_fresh:
            continue
        chosen = [attempts[i] for i in fresh]
        windows = windows_from_attempts(chosen, card.window_size, config.inputs, card.lateral_variants)
        after = int((ids > int(folder.name)).sum())
        checks.append(_paired(folder, load_checkpoint(folder)[0], prior, windows, after))
    return checks


def _paired(folder: Path, network, prior, windows, after: int) -> FreshCheck:
    reward = windows.reward.astype(np.float64)
    ours, theirs = (np.clip(executed_rewards(n, windows).astype(np.float64), 1e-7, 1 - 1e-7) for n in (network, prior))
    loss = [-(reward * np.log(p) + (1 - reward) * np.log(1 - p)) for p in (ours, theirs)]
    lower, higher = int((loss[0] < loss[1]).sum()), int((loss[0] > loss[1]).sum())
    return FreshCheck(
        folder.name,
        len(reward),
        after,
        float(loss[0].mean()),
        float(loss[1].mean()),
        ranking_auc(ours, reward),
        ranking_auc(theirs, reward),
        lower / max(len(reward), 1),
        sign_test(lower, higher),
    )


def ship(run: Path, config: LearnConfig, log=print, min_fresh: int = MIN_FRESH) -> dict | None:
    """Judge ``run``'s checkpoints (:func:`fresh_checks`), write ``run/shipped.json`` (the folder
    to use and every check) and return it; None for a run that did not begin from a model."""
    if start_checkpoint(run) is None:
        return None
    checks = fresh_checks(run, config, min_fresh)
    good = [check for check in checks if check.no_worse]
    chosen = run / "checkpoints" / good[-1].checkpoint if good else start_checkpoint(run)
    report = {"shipped": str(chosen), "adapted": bool(good), "min_fresh": min_fresh}
    report["checks"] = [_row(check) for check in checks]
    (run / "shipped.json").write_text(json.dumps(report, indent=2) + "\n")
    for check in checks:
        log(
            f"checkpoint {check.checkpoint} on {check.fresh} fresh attempts ({check.after} after it): "
            f"AUC {check.auc:.3f} against the start's {check.start_auc:.3f} (BCE {check.bce:.4f} / "
            f"{check.start_bce:.4f}, lower loss on {100 * check.lower_loss_share:.0f} %, p {check.sign_test_p:.3g})"
        )
    log(f"shipped: {chosen}" + ("" if good else " (the start: no adapted checkpoint ranked as well)"))
    return report


def _row(check: FreshCheck) -> dict:
    row = asdict(check) | {"no_worse": check.no_worse}
    return {key: (None if isinstance(value, float) and math.isnan(value) else value) for key, value in row.items()}
