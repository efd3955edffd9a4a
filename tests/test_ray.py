"""``binpick learn --ray`` on a local Ray cluster: the attempts, a crashed collector actor, a killed run."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from conftest import patience
from test_learn import _tiny_config

pytestmark = pytest.mark.slow


def _collector_processes() -> list[int]:
    """Process ids of Ray collector actors on this machine (Ray titles them ``ray::Collector...``)."""
    found = []
    for cmdline in Path("/proc").glob("[0-9]*/cmdline"):
        try:
            if cmdline.read_bytes().startswith(b"ray::Collector"):
                found.append(int(cmdline.parent.name))
        except OSError:
            continue
    return found


def _stored(run: Path) -> int:
    from binpick.data.store import AttemptStore

    if not (run / "attempts.sqlite").exists():
        return 0
    with AttemptStore(run / "attempts.sqlite", readonly=True) as store:
        return len(store)


def _wait_for(condition, seconds: float, alive=lambda: True) -> bool:
    """Whether ``condition`` came true while ``alive`` held, within ``seconds`` stretched by the load."""
    deadline = time.time() + patience(seconds)
    while time.time() < deadline and alive():
        if condition():
            return True
        time.sleep(0.3)
    return condition()


def test_ray_collection_survives_a_crashed_actor_and_a_killed_run(tmp_path):
    pytest.importorskip("ray")
    from dataclasses import replace

    from binpick import config
    from binpick.data.store import AttemptStore
    from binpick.learn.config import LearnConfig
    from binpick.learn.schedule import Schedule

    tiny = config.load(LearnConfig, _tiny_config(tmp_path, attempts=120))
    schedule = Schedule(random_attempts=60, boltzmann_until=90, retrain_every=60, curriculum=((0, 1),))
    path = config.save(replace(tiny, schedule=schedule), tmp_path / "ray.json")
    run = tmp_path / "run"
    command = [sys.executable, "-m", "binpick", "learn", "--out", str(run), "--config", str(path)]
    command += ["--ray", "--workers", "2"]
    driver = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    running = lambda: driver.poll() is None  # noqa: E731
    assert _wait_for(lambda: _stored(run) >= 20 and len(_collector_processes()) == 2, 240, running), "no collection"
    os.kill(_collector_processes()[0], signal.SIGKILL)  # a collector actor crashes
    crashed_at = _stored(run)
    assert _wait_for(lambda: _stored(run) >= crashed_at + 30, 240, running), "collection stopped after an actor crashed"
    os.kill(driver.pid, signal.SIGKILL)  # the whole run is killed
    output = driver.communicate()[0]
    assert "a collector actor died" in output
    killed_at = _stored(run)
    assert killed_at < 120
    done = subprocess.run(command, capture_output=True, text=True, timeout=patience(900))
    assert done.returncode == 0, done.stdout + done.stderr
    with AttemptStore(run / "attempts.sqlite", readonly=True) as store:
        attempts = store.attempts(with_crops=False)
    assert [a.id for a in attempts] == list(range(1, 121))  # nothing lost, nothing twice
    assert len({a.episode for a in attempts}) > 10
    assert (run / "checkpoints" / "000120" / "model.json").is_file()


def test_a_trainer_that_dies_while_retraining_is_retrained_not_a_traceback(tmp_path):
    ray = pytest.importorskip("ray")
    from types import SimpleNamespace

    from binpick.learn import ray_collect

    @ray.remote(max_restarts=3, max_task_retries=0)
    class DyingOnce:
        """Dies in its first retraining (as a killed trainer process), then retrains."""

        def retrain(self, attempts: int, threads: int) -> str:
            marker = tmp_path / "died"
            if not marker.exists():
                marker.write_text("x")
                os._exit(1)
            return str(tmp_path / f"{attempts:06d}")

    ray.init(include_dashboard=False, log_to_driver=False, configure_logging=False, num_cpus=1)
    try:
        rows, messages = [], []
        run = SimpleNamespace(
            config=SimpleNamespace(training_threads=1), log=messages.append, add_curve_row=rows.append
        )
        driver = ray_collect._RayRun.__new__(ray_collect._RayRun)  # the driver's training half only
        driver.ray, driver.run, driver.trainer, driver.trainer_deaths = ray, run, DyingOnce.remote(), 0
        driver._start_training(40)
        driver.finish()
    finally:
        ray.shutdown()
    assert rows == [tmp_path / "000040"] and driver.training is None
    assert messages == ["the trainer actor died retraining at 40 attempts; it retrains again"]
