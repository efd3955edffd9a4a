"""The writer's side of a run: the attempt store, progress lines, the learning curve, resume checks.

One process writes a run's store (the ``binpick learn`` process); collectors, local or on Ray,
send it their attempts.  A resumed run must ask for the settings it was started with (except how
long and on how many processes, :data:`~binpick.learn.config.EXECUTION_SETTINGS`), checked against
both ``config.json`` and the configuration recorded in the store.
"""

from __future__ import annotations

import csv
import hashlib
import json
import math
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from .. import config as config_io
from ..data.store import Attempt, AttemptStore
from ..errors import ConfigError
from ..model.checkpoint import read_card
from .checkpoints import newest_checkpoint
from .config import EXECUTION_SETTINGS, LearnConfig
from .retrain import retrain

__all__ = ["Run", "check_resume", "check_store_config", "retrain_if_due"]


class Run:
    """The writer's side of a run: the store, progress lines and the learning curve."""

    def __init__(self, out: Path, config: LearnConfig, log: Callable[[str], None], progress_every: int):
        self.out, self.config, self.log, self.progress_every = out, config, log, progress_every
        self.store = AttemptStore(out / "attempts.sqlite", create=True)
        self.recent: list[int] = []
        self.restart_clock()

    def restart_clock(self) -> None:
        """Measure the collection rate from now on (attempts copied or stored before do not count)."""
        self.started = time.perf_counter()
        self.started_count = len(self.store)

    def record(self, attempt: Attempt) -> int:
        """Store one attempt and print a progress line when due; returns the stored count."""
        self.store.add(attempt)
        self.recent = (self.recent + [attempt.reward])[-100:]
        done = len(self.store)
        if done % self.progress_every == 0 or done == self.config.attempts:
            rate = (done - self.started_count) / max(time.perf_counter() - self.started, 1e-9)
            eta = (self.config.attempts - done) / max(rate, 1e-9)
            params = attempt.method_params
            temperature = f" T={params['temperature']:.3f}" if "temperature" in params else ""
            self.log(
                f"[{done:6d}/{self.config.attempts}] {100 * done / self.config.attempts:3.0f}%  "
                f"{self.config.schedule.phase(done)}{temperature}  objects {attempt.object_count}  "
                f"grasp rate (last {len(self.recent)}) {100 * np.mean(self.recent):5.1f}%  "
                f"model {attempt.model_version}  {3600 * rate:.0f} attempts/h  ETA {eta / 60:.1f} min"
            )
        return done

    def add_curve_row(self, checkpoint: Path) -> None:
        """Append the learning-curve row of a finished retraining (curve.csv)."""
        card = read_card(checkpoint)
        attempts, report = int(card.provenance["attempts"]), card.provenance["train"]
        rewards = [a.reward for a in self.store.attempts(0, False, end=attempts)]
        since = rewards[-self.config.schedule.retrain_every :]
        row = {
            "attempts": attempts,
            "phase": self.config.schedule.phase(attempts),
            "grasp_rate_last_100": float(np.mean(rewards[-100:])) if rewards else math.nan,
            "grasp_rate_since_last_model": float(np.mean(since)) if since else math.nan,
            "validation_bce": report["validation_bce"],
            "validation_auc": report["validation_auc"],
            "train_windows": report["train_windows"],
            "train_seconds": report["seconds"],
            "wall_seconds": time.perf_counter() - self.started,
        }
        path = self.out / "curve.csv"
        new_file = not path.exists()
        with open(path, "a", newline="") as handle:
            writer = csv.DictWriter(handle, fieldnames=list(row))
            if new_file:
                writer.writeheader()
            writer.writerow(row)
        self.log(
            f"model {attempts:06d}: validation BCE {report['validation_bce']:.4f}, "
            f"AUC {report['validation_auc']:.3f}, trained {report['seconds']:.0f} s"
        )

    def next_episode(self) -> int:
        episode = int(self.store.get_meta("episode", 0)) + 1
        self.store.set_meta("episode", episode)
        return episode


def _differences(previous: LearnConfig, requested: LearnConfig) -> list[str]:
    """The settings in which two configurations differ, except how long and on how many processes."""
    old, new = (
        {k: v for k, v in config_io.to_dict(c).items() if k not in EXECUTION_SETTINGS} for c in (previous, requested)
    )
    return sorted(k for k in set(old) | set(new) if old.get(k) != new.get(k))


def check_resume(config_path: Path, config: LearnConfig) -> None:
    """A resumed run must ask for the same settings (except how long and on how many processes).

    The run's settings are read back through :class:`LearnConfig`, so a field added to the library
    since the run started counts with its default (which is what the run used: defaults keep the
    old behaviour), not as a difference.
    """
    if not config_path.exists():
        return
    different = _differences(config_io.load(LearnConfig, config_path), config)
    if different:
        raise ConfigError(
            f"{config_path}: this run was started with another configuration (differs in "
            f"{different}); use a new --out folder or the same settings (to resume it as it was "
            f"started: --config {config_path})"
        )


def check_store_config(store: AttemptStore, config: LearnConfig, out: Path) -> None:
    """The store records the resolved configuration it was collected with (and its SHA-256); a
    resume must ask for the same, even when ``config.json`` was deleted or replaced."""
    recorded = store.get_meta("config")
    if recorded is not None:
        different = _differences(config_io.from_dict(LearnConfig, recorded, f"{out}/attempts.sqlite"), config)
        if different:
            raise ConfigError(
                f"{out / 'attempts.sqlite'}: its attempts were collected with another configuration (differs in "
                f"{different}); use a new --out folder or the settings recorded in the store "
                '(binpick validate --json shows them as "config")'
            )
    resolved = config_io.to_dict(config)
    store.set_meta("config", resolved)
    store.set_meta("config_sha256", hashlib.sha256(json.dumps(resolved, sort_keys=True).encode()).hexdigest())


def retrain_if_due(run: Run) -> None:
    """A run stopped during a retraining resumes by doing it: the attempts stored since the newest
    checkpoint include one at which a retraining was due (else the next attempts would be
    collected with the older model, silently)."""
    stored, schedule = len(run.store), run.config.schedule
    newest = newest_checkpoint(run.out)
    trained = int(newest.name) if newest is not None else 0
    if stored < run.config.attempts and any(schedule.retrain_due(n) for n in range(trained + 1, stored + 1)):
        run.log(f"a retraining was due at {stored} attempts and had not finished: retraining first")
        run.add_curve_row(retrain(run.out, run.config, stored, log=run.log))
