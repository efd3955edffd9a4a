"""``binpick learn --ray [ADDRESS]``: collectors and the trainer as Ray actors, this process the one writer.

The same run folder and results as the local paths (:mod:`binpick.learn.loop`).  Each collector
actor holds one cell and its planner (:class:`~binpick.learn.collector.Collector`, with a copy of the
run's cell source) and plays the scenes it is given one attempt per call (two
calls queued, so it never waits for the driver), so a crashed actor loses at most the attempt it
was playing: Ray restarts it and it gets a new scene.  The
driver (the ``binpick learn`` process) stores every attempt, hands out scenes and starts the
trainer actor every ``retrain_every`` attempts; collectors switch to a checkpoint once it is
complete in the run folder, which every node must therefore see at the same path (one machine, or
a shared file system).  Killing the driver ends the run like a kill of the local path does: the
store keeps every attempt, the actors die with their driver, the same command resumes.

Without ADDRESS (``LearnConfig.ray = "local"``) a local Ray instance is started on this machine;
with one (``auto`` or ``ray://host:10001``) the run joins that cluster.  ``workers`` collectors
(at least 1), one CPU each; the trainer asks for none (it runs beside them, as on the local path).
"""

from __future__ import annotations

import time
from pathlib import Path

from ..cell.source import CellSource
from ..errors import UsageError
from .checkpoints import newest_checkpoint
from .collector import Collector as _CellCollector
from .retrain import retrain
from .run import Run

__all__ = ["learn_on_ray"]

_AHEAD = 2
"""``next_attempt`` calls in flight per collector: one being played, one queued behind it."""
_RESTARTS = 10
"""How often Ray restarts a crashed collector or trainer actor before the run gives up."""


def _actors(config, out: Path, cells: CellSource):
    """(collector actor class, trainer actor class) for this run."""
    import ray

    @ray.remote(num_cpus=1, max_restarts=_RESTARTS, max_task_retries=0)
    class Collector:
        """One cell: plays a scene one attempt per call."""

        def __init__(self):
            import torch

            torch.set_num_threads(1)
            self.collector = _CellCollector(config, out, cells, threads=1)
            self.scene = None

        def start(self, episode: int, count: int) -> None:
            self.scene = self.collector.play_scene(episode, count)

        def next_attempt(self):
            """The scene's next attempt, or None when it has ended (or none was started here)."""
            if self.scene is None:
                return None
            attempt = next(self.scene, None)
            if attempt is None:
                self.scene = None
            return attempt

    @ray.remote(num_cpus=0, max_restarts=_RESTARTS, max_task_retries=0)  # beside the collectors, as locally
    class Trainer:
        def retrain(self, attempts: int, threads: int) -> str:
            return str(retrain(out, config, attempts, threads))

    return Collector, Trainer


class _RayRun:
    """The driver's side: collectors in flight, the trainer, the store (through ``run``)."""

    def __init__(self, run: Run, cells: CellSource):
        import ray

        self.ray, self.run = ray, run
        config = run.config
        Collector, Trainer = _actors(config, run.out, cells)
        self.collectors = [Collector.remote() for _ in range(max(1, config.workers))]
        self.trainer = Trainer.remote()
        self.training = None
        self.trainer_deaths = 0
        """Deaths of the trainer actor since its last finished retraining."""
        newest = newest_checkpoint(run.out)
        self.last_trained = int(newest.name) if newest is not None else 0
        self.in_flight = {}
        """Object ref of a pending ``next_attempt`` -> the index of the collector that runs it."""
        self.pending = [0] * len(self.collectors)
        """Per collector, how many of its ``next_attempt`` calls are in flight."""
        for index in range(len(self.collectors)):
            self._new_scene(index)

    def _ask(self, index: int) -> None:
        self.in_flight[self.collectors[index].next_attempt.remote()] = index
        self.pending[index] += 1

    def _new_scene(self, index: int) -> None:
        """Give collector ``index`` the next scene and ask it for ``_AHEAD`` attempts (an actor runs
        its calls in order, so it plays the next attempt while the driver stores the last)."""
        self.collectors[index].start.remote(self.run.next_episode(), len(self.run.store))
        for _ in range(_AHEAD):
            self._ask(index)

    def step(self) -> None:
        """Store the next attempt that comes back (or start a new scene); retrain when due."""
        ready, _ = self.ray.wait(list(self.in_flight), num_returns=1, timeout=1.0)
        for ref in ready:
            index = self.in_flight.pop(ref)
            self.pending[index] -= 1
            try:
                attempt = self.ray.get(ref)
            except self.ray.exceptions.RayActorError:  # crashed: Ray restarts it; its attempts in flight are lost
                self.run.log("a collector actor died; it is restarted with a new scene")
                attempt = None
            if attempt is not None:
                self.run.record(attempt)
                self._ask(index)
            elif self.pending[index] == 0:  # its scene has ended (every later call says so too)
                self._new_scene(index)
        self._train_when_due()

    def _train_when_due(self) -> None:
        done, config = len(self.run.store), self.run.config
        if self.training is not None:
            finished, _ = self.ray.wait([self.training], timeout=0)
            if not finished:
                return
            self._take_training()
        if (
            self.training is None
            and done - self.last_trained >= config.schedule.retrain_every
            and done < config.attempts
        ):
            self._start_training(done)

    def _start_training(self, attempts: int) -> None:
        self.training = self.trainer.retrain.remote(attempts, self.run.config.training_threads or 1)
        self.last_trained = attempts

    def _take_training(self) -> None:
        """Record the finished retraining; a trainer that died during it is restarted by Ray and
        retrains the same attempts (after ``_RESTARTS`` deaths in a row, a UsageError)."""
        try:
            checkpoint = Path(self.ray.get(self.training))
        except self.ray.exceptions.RayActorError as error:
            self.trainer_deaths += 1
            if self.trainer_deaths > _RESTARTS:
                raise UsageError(
                    f"the trainer actor died {self.trainer_deaths} times retraining at {self.last_trained} attempts "
                    f"({type(error).__name__}); see Ray's logs (/tmp/ray/session_latest/logs); resume the run to go on"
                ) from None
            self.run.log(f"the trainer actor died retraining at {self.last_trained} attempts; it retrains again")
            return self._start_training(self.last_trained)
        self.trainer_deaths, self.training = 0, None
        self.run.add_curve_row(checkpoint)

    def finish(self) -> None:
        while self.training is not None:
            self.ray.wait([self.training])
            self._take_training()


def learn_on_ray(run: Run, cells: CellSource, address: str | None) -> None:
    """Collect ``run.config.attempts`` attempts with Ray actors (see the module docstring)."""
    try:
        import ray
    except ImportError:
        raise UsageError("--ray needs Ray: pip install 'binpick[ray]'") from None

    if not ray.is_initialized():
        address = None if address in (None, "", "local") else address
        ray.init(address=address, include_dashboard=False, log_to_driver=False, configure_logging=False)
    started = time.perf_counter()
    ray_run = _RayRun(run, cells)
    try:
        while len(run.store) < run.config.attempts:
            ray_run.step()
        ray_run.finish()
    finally:
        for actor in [*ray_run.collectors, ray_run.trainer]:
            ray.kill(actor, no_restart=True)
        run.log(f"ray: {len(run.store) - run.started_count} attempts in {time.perf_counter() - started:.0f} s")
