"""``binpick learn``: the self-supervised loop, resumable from what is on disk.

A run folder holds::

    config.json          the resolved LearnConfig (a resumed run must ask for the same)
    attempts.sqlite      every attempt (binpick.data.store), committed one by one
    checkpoints/NNNNNN/  the network retrained after NNNNNN attempts (safetensors + card)
    curve.csv            the learning curve: one row per retraining

The loop is handed a cell source (:mod:`binpick.cell.source`): the simulator's
(:class:`binpick.sim.cell_source.SimCellSource`, which the CLI wires), a user's cell, or one cell
object.  Collectors (:mod:`~binpick.learn.collector`) play its scenes; every ``retrain_every``
attempts the network is retrained on all attempts so far (warm-started from the last checkpoint,
:mod:`~binpick.learn.retrain`) and the collectors switch to it.  Interrupting the process loses at
most the attempts in flight; the same command continues where it stopped.

Three ways to run, the same results format (:mod:`~binpick.learn.run` writes them):

* ``workers = 0``: this process alternates between collecting and training; the run is
  reproducible from its seed (tests, small runs).
* ``workers = N >= 1``: N collector processes (:mod:`~binpick.learn.parallel`).
* ``ray``: collectors and the trainer as Ray actors (:mod:`~binpick.learn.ray_collect`).
"""

from __future__ import annotations

from pathlib import Path

from .. import config as config_io
from ..cell.source import CellSource, FactoryCellSource
from ..errors import ConfigError
from .checkpoints import newest_checkpoint
from .collector import Collector
from .config import LearnConfig
from .retrain import retrain
from .run import Run, check_resume, check_store_config, retrain_if_due
from .run_lock import run_lock
from .ship import ship
from .start import start_from

__all__ = ["learn"]


def learn(
    out: str | Path, config: LearnConfig, cells: CellSource | None = None, log=print, progress_every: int = 25
) -> dict:
    """Run or resume a learning run in ``out`` (see the module docstring); returns a summary.

    ``cells``: where each episode's cell comes from; None only with ``config.cell`` (a user's
    ``module:function``; the simulator's source is :class:`binpick.sim.cell_source.SimCellSource`,
    built from :func:`binpick.learn.config.simulator_settings`).  Collector processes get a copy of
    it, so it must pickle when ``workers`` or ``ray`` are set.
    """
    if config.workers < 0:
        raise ConfigError("workers must be >= 0")
    if cells is None:
        if config.cell is None:
            raise ConfigError("learn needs a cell source (e.g. binpick.sim.cell_source.SimCellSource) or config.cell")
        cells = FactoryCellSource(config.cell)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    with run_lock(out, log):
        return _learn_locked(out, config, cells, log, progress_every)


def _learn_locked(out: Path, config: LearnConfig, cells: CellSource, log, progress_every: int) -> dict:
    check_resume(out / "config.json", config)
    run = Run(out, config, log, progress_every)
    try:
        check_store_config(run.store, config, out)
        config_io.save(config, out / "config.json")
        if config.start_from is not None and not len(run.store):
            start_from(run, config.start_from)
        if len(run.store) and newest_checkpoint(out) is not None:
            log(f"resuming from {newest_checkpoint(out)} with {len(run.store)} attempts in the store")
        retrain_if_due(run)
        _collect(run, cells)
        newest = newest_checkpoint(out)
        if len(run.store) and (newest is None or int(newest.name) < len(run.store)):
            run.add_curve_row(retrain(out, config, len(run.store), log=log))  # the final model sees every attempt
        newest = newest_checkpoint(out)
        shipped = ship(out, config, log)  # a run begun from a model hands on no checkpoint worse than it
        summary = {**run.store.summary(), "run": str(out), "newest_checkpoint": str(newest) if newest else None}
        return summary | ({"shipped": shipped["shipped"]} if shipped else {})
    finally:
        run.store.close()


def _collect(run: Run, cells: CellSource) -> None:
    """Collect until the store holds ``config.attempts`` attempts, the way the config asks."""
    if run.config.ray is not None:
        from .ray_collect import learn_on_ray

        learn_on_ray(run, cells, run.config.ray)
    elif run.config.workers == 0:
        _learn_alternating(run, cells)
    else:
        from .parallel import learn_parallel

        learn_parallel(run, cells)


def _learn_alternating(run: Run, cells: CellSource) -> None:
    config, schedule = run.config, run.config.schedule
    collector = Collector(config, run.out, cells)
    while len(run.store) < config.attempts:
        for attempt in collector.play_scene(run.next_episode(), len(run.store)):
            done = run.record(attempt)
            if schedule.retrain_due(done) and done < config.attempts:
                run.add_curve_row(retrain(run.out, config, done, log=run.log))
            if done >= config.attempts:
                break
