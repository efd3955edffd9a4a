"""Fig. 7 of the paper: validation BCE of the grasp reward with auxiliary regression tasks, by training-set size.

Variants: no auxiliary head, the final gripper width, the controller's lateral angles (b, c), both
(paper Sec. IV-D).  Each variant is trained from scratch with the same seed on the first N attempts
of the training scenes and scored on one fixed set of held-out scenes (the store's validation
side, by the same scene hash the learning loop uses), so sizes and variants are comparable.
``binpick report --aux-store STORE`` writes the rows to ``aux_tasks.csv`` in the results folder.
"""

from __future__ import annotations

import csv
import dataclasses
import time
from dataclasses import dataclass
from pathlib import Path

from ..errors import ConfigError

__all__ = ["AuxTasksConfig", "VARIANTS", "aux_task_rows", "write_aux_tasks_csv"]

VARIANTS = {"none": (False, False), "width": (False, True), "lateral": (True, False), "both": (True, True)}
"""Variant name -> (auxiliary lateral head, auxiliary width head)."""


@dataclass(frozen=True)
class AuxTasksConfig:
    """How Fig. 7 is measured."""

    sizes: tuple[int, ...] = (1000, 3000, 9000)
    """Training-set sizes [attempts from the start of the store]."""
    steps: int = 1500
    """Optimizer steps per variant and size."""
    learning_rate: float = 1e-3

    def __post_init__(self) -> None:
        if not self.sizes or min(self.sizes) < 1 or self.steps < 1 or not self.learning_rate > 0:
            raise ConfigError("sizes and steps must be positive and the learning rate above 0")


def aux_task_rows(store_path: str | Path, config: AuxTasksConfig = AuxTasksConfig(), log=print) -> list[dict]:
    """One row per (size, variant): validation BCE and AUC of a network trained on that many attempts."""
    from ..data.store import AttemptStore
    from ..learn.train import TrainConfig, executed_rewards, ranking_auc, train_network, validation_bce
    from ..learn.windows import split_by_scene, windows_from_attempts
    from ..model.inputs import InputConfig
    from ..model.network import architecture

    with AttemptStore(store_path, readonly=True) as store:
        attempts = store.attempts()
    base = architecture("fast")
    windows = windows_from_attempts(attempts, base.receptive_field, InputConfig())
    train_index, validation_index = split_by_scene(windows.scene)
    validation = windows.subset(validation_index)
    log(f"{len(attempts)} attempts: {len(train_index)} training windows, {len(validation)} held-out windows")
    rows = []
    for size in config.sizes:
        subset = windows.subset(train_index[train_index < size])
        for variant, (lateral, width) in VARIANTS.items():
            started = time.perf_counter()
            network_config = dataclasses.replace(base, aux_lateral=lateral, aux_width=width)
            train = TrainConfig(learning_rate=config.learning_rate, steps=config.steps)
            network, _ = train_network(subset, network_config, train)
            bce = validation_bce(network, validation)
            auc = ranking_auc(executed_rewards(network, validation), validation.reward)
            rows.append(
                {
                    "variant": variant,
                    "attempts": size,
                    "train_windows": len(subset),
                    "validation_windows": len(validation),
                    "validation_bce": bce,
                    "validation_auc": auc,
                    "steps": config.steps,
                    "seconds": time.perf_counter() - started,
                }
            )
            log(
                f"  {size:6d} attempts, {variant:8s}: validation BCE {bce:.4f}, AUC {auc:.3f} "
                f"({rows[-1]['seconds']:.0f} s)"
            )
    return rows


def write_aux_tasks_csv(rows: list[dict], out: str | Path) -> Path:
    """Write :func:`aux_task_rows`' rows as CSV (the file ``binpick report`` reads for Fig. 7)."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with open(out, "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    return out
