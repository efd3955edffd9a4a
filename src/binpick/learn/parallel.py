"""Parallel collection: N collector processes play scenes, this process alone writes their attempts.

Retraining runs in its own process, on the attempts stored when it starts, while the collectors go
on (as the paper's robot did); a collector switches to a new checkpoint before its next attempt
once the checkpoint is complete on disk.  When retraining takes longer than ``retrain_every``
attempts, the next one starts as soon as it ends, so checkpoints may be further apart than
``retrain_every``.  The order of attempts depends on process timing, so such a run is not
bit-for-bit reproducible.  Worker processes end within half a second of their parent's death.
"""

from __future__ import annotations

import multiprocessing
import os
import queue
import threading
import time
from pathlib import Path

from ..cell.source import CellSource
from .checkpoints import newest_checkpoint
from .collector import Collector
from .config import LearnConfig
from .retrain import retrain
from .run import Run

__all__ = ["learn_parallel"]


def learn_parallel(run: Run, cells: CellSource) -> None:
    """Collect ``run.config.attempts`` attempts with ``workers`` collector processes (see the module docstring)."""
    supervisor = _Supervisor(run, cells)
    supervisor.start_collectors()
    try:
        while len(run.store) < run.config.attempts:
            supervisor.collect_trainer()
            supervisor.maybe_retrain()
            supervisor.take_result()
        supervisor.finish_training()
    finally:
        supervisor.stop()


class _Supervisor:
    """The main process of a parallel run: collectors send attempts, it alone writes them, and a
    retraining process runs beside them every ``retrain_every`` attempts."""

    def __init__(self, run: Run, cells: CellSource):
        self.run = run
        self.context = multiprocessing.get_context("spawn")  # fork would copy torch's and MuJoCo's threads and GL state
        self.tasks, self.results = self.context.Queue(), self.context.Queue()
        config = run.config
        self.threads = config.training_threads or max(1, (os.cpu_count() or 1) - config.workers)
        self.workers = [
            self.context.Process(
                target=_collector_process,
                args=(config, run.out, cells, self.tasks, self.results),
                daemon=True,
                name=f"binpick-collector-{i}",
            )
            for i in range(config.workers)
        ]
        self.trainer = None
        newest = newest_checkpoint(run.out)
        self.last_trained = int(newest.name) if newest is not None else 0

    def start_collectors(self) -> None:
        for worker in self.workers:
            worker.start()
        for _ in self.workers:
            self.tasks.put((self.run.next_episode(), len(self.run.store)))

    def collect_trainer(self) -> None:
        """A finished retraining adds its curve row; a failed one stops the run."""
        if self.trainer is None or self.trainer.is_alive():
            return
        if self.trainer.exitcode != 0:
            raise RuntimeError(f"retraining failed (exit code {self.trainer.exitcode}); see the messages above")
        self.run.add_curve_row(newest_checkpoint(self.run.out))
        self.trainer = None

    def maybe_retrain(self) -> None:
        done, config = len(self.run.store), self.run.config
        if (
            self.trainer is None
            and done - self.last_trained >= config.schedule.retrain_every
            and done < config.attempts
        ):
            self.trainer = self.context.Process(
                target=_retrain_process,
                args=(self.run.out, config, done, self.threads),
                daemon=True,
                name="binpick-trainer",
            )
            self.trainer.start()
            self.last_trained = done

    def take_result(self) -> None:
        """Record the next attempt, or give a collector that finished its scene the next one."""
        try:
            kind, payload = self.results.get(timeout=1.0)
        except queue.Empty:
            dead = [w.name for w in self.workers if not w.is_alive()]
            if dead:
                raise RuntimeError(
                    f"collector process(es) {dead} stopped unexpectedly; see the messages above"
                ) from None
            return
        if kind == "attempt":
            self.run.record(payload)
        else:
            self.tasks.put((self.run.next_episode(), len(self.run.store)))

    def finish_training(self) -> None:
        if self.trainer is not None:
            self.trainer.join()
            if self.trainer.exitcode == 0:
                self.run.add_curve_row(newest_checkpoint(self.run.out))

    def stop(self) -> None:
        for worker in self.workers:
            worker.terminate()
        for worker in self.workers:
            worker.join(timeout=5)
        if self.trainer is not None and self.trainer.is_alive():
            self.trainer.terminate()


def _exit_with_parent(interval: float = 0.5) -> None:
    """End this worker process within ``interval`` [s] of its parent's death, whatever it is doing
    (training, or blocked on a full result pipe that nobody reads any more)."""
    parent = multiprocessing.parent_process()
    if parent is None:
        return

    def watch() -> None:
        while parent.is_alive():
            time.sleep(interval)
        os._exit(3)

    threading.Thread(target=watch, daemon=True, name="binpick-parent-watch").start()


def _collector_process(config: LearnConfig, out: Path, cells: CellSource, tasks, results) -> None:
    """A collector worker: plays the scenes it is sent ((episode, count) or None to stop)."""
    import torch

    _exit_with_parent()

    torch.set_num_threads(1)
    parent = multiprocessing.parent_process()
    collector = Collector(config, out, cells, threads=1)
    while True:
        try:
            task = tasks.get(timeout=1.0)
        except queue.Empty:
            if parent is not None and not parent.is_alive():
                return  # the writer is gone (killed): stop rather than collect into nothing
            continue
        if task is None:
            return
        episode, count = task
        for attempt in collector.play_scene(episode, count):
            results.put(("attempt", attempt))
            if parent is not None and not parent.is_alive():
                return
        results.put(("scene_done", episode))


def _retrain_process(out: Path, config: LearnConfig, attempts: int, threads: int) -> None:
    _exit_with_parent()
    retrain(out, config, attempts, threads)
