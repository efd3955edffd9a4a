"""The learning loop: schedule, windows and augmentations, the split by scene, a toy run and resume."""

import contextlib
import csv
import importlib.util
import io
import json
import math
import subprocess
import sys

import numpy as np
import pytest

from binpick import config
from binpick.learn.schedule import Schedule
from binpick.learn.windows import Augmentation, augment, split_by_scene
from conftest import patience


def test_schedule_methods_and_temperatures_at_given_counts():
    schedule = Schedule(
        random_attempts=4000,
        boltzmann_until=18000,
        temperature_start=0.3,
        temperature_end=0.03,
        epsilon=0.1,
        retrain_every=200,
    )
    assert schedule.selection(0) == ("uniform", {}) and schedule.selection(3999) == ("uniform", {})
    method, params = schedule.selection(4000)
    assert method == "boltzmann" and math.isclose(params["temperature"], 0.3)
    assert math.isclose(schedule.temperature(11000), math.sqrt(0.3 * 0.03))  # geometric midpoint
    assert math.isclose(schedule.selection(17999)[1]["temperature"], 0.03, rel_tol=1e-3)
    assert schedule.selection(18000) == ("epsilon_greedy", {"epsilon": 0.1})
    assert [schedule.retrain_due(n) for n in (0, 199, 200, 400)] == [False, False, True, True]
    assert [schedule.objects(n) for n in (0, 1999, 2000, 6000, 50000)] == [1, 1, 5, 10, 20]
    with pytest.raises(ValueError):
        Schedule(random_attempts=10, boltzmann_until=5)


def test_augmentations_keep_shapes_and_ranges():
    rng = np.random.default_rng(0)
    x = rng.random((16, 4, 32, 32)).astype(np.float32)
    x[:, :, :4, :4] = 0.0  # unknown cells
    y = augment(x, rng, Augmentation(), height_scale=0.2)
    assert y.shape == x.shape and y.dtype == np.float32
    assert y.min() >= 0.0 and y.max() <= 1.0
    assert (y[:, :, :4, :4] == 0).all()  # unknown stays unknown
    assert not np.allclose(y, x) and np.isfinite(y).all()
    assert (y == 0).mean() > (x == 0).mean()  # black noise added


def test_split_never_puts_one_scene_on_both_sides():
    scenes = np.array([f"0-{i // 4}" for i in range(400)])
    train, validation = split_by_scene(scenes, 0.25)
    assert set(scenes[train]).isdisjoint(set(scenes[validation]))
    assert len(train) + len(validation) == 400 and 0.1 < len(validation) / 400 < 0.4
    np.testing.assert_array_equal(split_by_scene(scenes, 0.25)[1], validation)  # stable


def _tiny_config(tmp_path, attempts):
    pytest.importorskip("torch")
    pytest.importorskip("mujoco")
    from binpick.learn.config import LearnConfig
    from binpick.learn.train import TrainConfig
    from binpick.model.network import LayerSpec, architecture

    tiny = architecture(
        "fast", layers=(LayerSpec(4, 4, 1, 2), LayerSpec(4, 5), LayerSpec(4, 3, 2), LayerSpec(4, 3, 2), LayerSpec(4, 3))
    )
    learn_config = LearnConfig(
        attempts=attempts,
        network=tiny,
        rotations=6,
        train=TrainConfig(steps=5, batch_size=8),
        schedule=Schedule(random_attempts=6, boltzmann_until=12, retrain_every=6, curriculum=((0, 1), (6, 3))),
    )
    path = tmp_path / "learn.json"
    config.save(learn_config, path)
    return path


@pytest.mark.slow
def _learn(out, learn_config, **kwargs):
    """``learn`` in the simulator (the cell source the CLI wires)."""
    from binpick.cli.learn import simulator_source
    from binpick.learn import loop

    return loop.learn(out, learn_config, simulator_source(learn_config), **kwargs)


@pytest.mark.slow  # a learning run or many plans with the real model: tens of seconds
def test_toy_learn_run_end_to_end_and_resume(tmp_path):
    path = _tiny_config(tmp_path, attempts=12)
    run = tmp_path / "run"
    command = [sys.executable, "-m", "binpick", "learn", "--out", str(run), "--config", str(path)]
    first = subprocess.run(command + ["--attempts", "12"], capture_output=True, text=True, timeout=600)
    assert first.returncode == 0, first.stderr
    assert (run / "config.json").is_file() and (run / "checkpoints" / "000012" / "weights.safetensors").is_file()
    rows = list(csv.DictReader(open(run / "curve.csv")))
    assert [int(r["attempts"]) for r in rows] == [6, 12]
    assert "grasp rate" in first.stdout and "%" in first.stdout  # the progress line
    card = json.loads((run / "checkpoints" / "000012" / "model.json").read_text())
    resolved = json.loads((run / "config.json").read_text())
    assert card["provenance"]["controller"] == resolved["lateral"]  # the controller it learned with
    # Other settings are another configuration: refused, nothing changed.
    clash = subprocess.run(command + ["--mode", "planar"], capture_output=True, text=True, timeout=600)
    assert clash.returncode == 2 and "another configuration" in clash.stderr and "mode" in clash.stderr
    assert "--config" in clash.stderr and "config.json" in clash.stderr  # says how to resume it
    # Resuming: a run interrupted at 12 attempts of 12 continues from the store and the checkpoint.
    again = subprocess.run(command + ["--attempts", "12"], capture_output=True, text=True, timeout=600)
    assert again.returncode == 0
    validate = subprocess.run(
        [sys.executable, "-m", "binpick", "validate", str(run / "attempts.sqlite"), "--json"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    report = json.loads(validate.stdout)
    assert report["attempts"] == 12 and report["integrity"] == "ok"
    assert report["config"] == json.loads((run / "config.json").read_text())  # what a resume must ask for
    # A run started before a setting was added to the library (its config.json lacks it) resumes
    # with that setting's default, with or without --config.
    stored = json.loads((run / "config.json").read_text())
    del stored["lateral"]["slope_statistic"]
    (run / "config.json").write_text(json.dumps(stored))
    for older in (command, command[:-2]):
        resumed = subprocess.run(older + ["--attempts", "12"], capture_output=True, text=True, timeout=600)
        assert resumed.returncode == 0, resumed.stderr
    # Training longer: the same run, a larger target, continues from the store.
    # without --config: the run's own config.json
    longer = subprocess.run(command[:-2] + ["--attempts", "18"], capture_output=True, text=True, timeout=600)
    assert longer.returncode == 0, longer.stderr
    assert [int(r["attempts"]) for r in csv.DictReader(open(run / "curve.csv"))] == [6, 12, 18]
    assert set(report["methods"]) <= {"uniform", "boltzmann", "epsilon_greedy"}


@pytest.mark.slow
def test_resume_after_kill_continues_where_it_stopped(tmp_path):
    import os
    import signal
    import time

    path = _tiny_config(tmp_path, attempts=30)
    run = tmp_path / "run"
    command = [sys.executable, "-m", "binpick", "learn", "--out", str(run), "--config", str(path)]
    child = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    from binpick.data.store import AttemptStore

    deadline = time.time() + 300
    while time.time() < deadline:
        time.sleep(0.5)
        store_path = run / "attempts.sqlite"
        if store_path.exists():
            with AttemptStore(store_path, readonly=True) as store:
                if len(store) >= 8:
                    break
    os.kill(child.pid, signal.SIGKILL)
    child.wait()
    with AttemptStore(run / "attempts.sqlite", readonly=True) as store:
        before = len(store)
    assert 8 <= before < 30
    done = subprocess.run(command, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    with AttemptStore(run / "attempts.sqlite", readonly=True) as store:
        assert len(store) == 30
        ids = [a.id for a in store.attempts(with_crops=False)]
    assert ids == list(range(1, 31))


@pytest.mark.slow
def test_parallel_collectors_with_one_writer_and_training_beside_them(tmp_path):
    path = _tiny_config(tmp_path, attempts=18)
    run = tmp_path / "run"
    command = [sys.executable, "-m", "binpick", "learn", "--out", str(run), "--config", str(path), "--workers", "2"]
    done = subprocess.run(command, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    from binpick.data.store import AttemptStore

    with AttemptStore(run / "attempts.sqlite", readonly=True) as store:
        attempts = store.attempts(with_crops=False)
    assert [a.id for a in attempts] == list(range(1, 19))
    # Both collectors contributed (each plays its own scenes); whether a retraining finished before
    # the last toy attempt depends on timing, so the model switch is tested on its own below.
    assert len({a.episode for a in attempts}) >= 2
    assert attempts[0].model_version == 0
    rows = [int(r["attempts"]) for r in csv.DictReader(open(run / "curve.csv"))]
    assert rows[-1] == 18 and rows == sorted(rows)
    assert (run / "checkpoints" / "000018" / "model.json").is_file()
    assert not list((run / "checkpoints").glob(".partial-*"))  # no half-written checkpoint left behind
    # The worker count is how the run is executed, not what it learns: resuming with another is allowed.
    again = subprocess.run(command[:-1] + ["0", "--attempts", "20"], capture_output=True, text=True, timeout=600)
    assert again.returncode == 0, again.stderr


@pytest.mark.slow
def test_collector_switches_to_a_checkpoint_once_it_is_complete(tmp_path):
    from binpick import config as config_io
    from binpick.cli.learn import simulator_source
    from binpick.data.store import AttemptStore
    from binpick.learn.collector import Collector
    from binpick.learn.config import LearnConfig
    from binpick.learn.retrain import retrain

    learn_config = config_io.load(LearnConfig, _tiny_config(tmp_path, attempts=6))
    run = tmp_path / "run"
    run.mkdir()
    collector = Collector(learn_config, run, simulator_source(learn_config))
    with AttemptStore(run / "attempts.sqlite", create=True) as store:
        for attempt in collector.play_scene(episode=1, count=0):
            store.add(attempt)
        for attempt in collector.play_scene(episode=2, count=len(store)):
            store.add(attempt)
        stored = len(store)
    assert stored >= 2 and collector.version == 0
    # A half-written checkpoint (no card yet) is not taken.
    (run / "checkpoints" / "000099").mkdir(parents=True)
    collector.refresh_model()
    assert collector.version == 0
    retrain(run, learn_config, stored)
    collector.refresh_model()
    assert collector.version == stored
    attempt = next(collector.play_scene(episode=3, count=stored))
    assert attempt.model_version == stored
    assert attempt.method == learn_config.schedule.selection(stored)[0]  # no longer uniform: a model exists


def _random_store(path, count: int) -> None:
    """A store of ``count`` attempts over 10 scenes: random two-level crops, success where the centre is raised."""
    from binpick.data.store import Attempt, AttemptStore

    rng = np.random.default_rng(0)
    with AttemptStore(path, create=True) as store:
        for i in range(count):
            height = np.where(rng.random((48, 48)) < 0.5, 0.03, 0.0).astype(np.float32)
            fields = (f"s{i % 10}", i % 10, i % 10, i, 0.0, 0.0, 0.0, i % 4, 0.01, 0.0, 0.0, "uniform")
            color = rng.integers(0, 255, (48, 48, 3), dtype=np.uint8)
            store.add(Attempt(*fields, int(height[24, 24] > 0), 0.02, crop_height=height, crop_color=color))


@pytest.mark.slow
def test_train_command_trains_from_a_store(tmp_path):
    pytest.importorskip("torch")

    _random_store(tmp_path / "a.sqlite", 40)
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "binpick",
            "train",
            "--store",
            str(tmp_path / "a.sqlite"),
            "--out",
            str(tmp_path / "ckpt"),
            "--steps",
            "20",
            "--json",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    assert report["train_windows"] + report["validation_windows"] == 40
    assert (tmp_path / "ckpt" / "model.json").is_file()
    onnx = tmp_path / "ckpt" / "model.onnx"
    if importlib.util.find_spec("onnxruntime"):  # the deployment install can plan with a trained checkpoint
        assert report["onnx"] == str(onnx) and onnx.is_file()
        onnx.unlink()
        from binpick.cli import main

        assert main(["export", str(tmp_path / "ckpt")]) == 0 and onnx.is_file()  # checked against torch
        from binpick.model.backend import load_model

        model = load_model(tmp_path / "ckpt", "onnx")
        assert type(model.backend).__name__ == "OnnxBackend" and type(model.split).__name__ == "OnnxSplit"


def test_ranking_auc_by_hand():
    pytest.importorskip("torch")
    from binpick.learn.train import ranking_auc

    assert ranking_auc(np.array([0.1, 0.4, 0.35, 0.8]), np.array([0, 0, 1, 1])) == 0.75  # 3 of 4 pairs in order
    assert ranking_auc(np.array([0.2, 0.9]), np.array([0, 1])) == 1.0
    assert math.isnan(ranking_auc(np.array([0.2, 0.9]), np.array([1, 1])))


@pytest.mark.slow
def test_a_run_over_randomized_cells_learns_every_opening_and_records_the_ranges(tmp_path):
    from dataclasses import replace

    from binpick.cell.ranges import CellRanges
    from binpick.data.store import AttemptStore
    from binpick.gripper import ANY_GRIPPER_WIDTHS
    from binpick.learn.config import LearnConfig

    tiny = config.load(LearnConfig, _tiny_config(tmp_path, attempts=12))
    ranges = CellRanges(home_fraction=0.0, bin_side=(0.2, 0.3), sensors=("realsense-d435-640x480",))
    run = tmp_path / "run"
    _learn(run, replace(tiny, cells=ranges), log=lambda line: None)
    card = json.loads((run / "checkpoints" / "000012" / "model.json").read_text())
    assert card["primitive_widths"] == list(ANY_GRIPPER_WIDTHS) and card["network"]["primitives"] == 6
    assert card["provenance"]["cells"]["bin_side"] == [0.2, 0.3]
    with AttemptStore(run / "attempts.sqlite", readonly=True) as store:
        attempts = store.attempts()
    assert len(attempts) == 12 and len({a.episode for a in attempts}) >= 2
    assert all(0 <= a.primitive < 6 for a in attempts)
    # The resolved config round-trips with its ranges (a resume asks for the same cells).
    assert config.load(LearnConfig, run / "config.json").cells == ranges


def _children(pid: int) -> list[int]:
    """Process ids whose parent is ``pid`` (from /proc)."""
    from pathlib import Path

    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            found.append(int(stat.parent.name))
    return found


def _alive(pid: int) -> bool:
    from pathlib import Path

    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.slow
def test_killing_the_writer_ends_its_collectors_and_trainer(tmp_path):
    import os
    import signal
    import time

    path = _tiny_config(tmp_path, attempts=400)
    run = tmp_path / "run"
    command = [sys.executable, "-m", "binpick", "learn", "--out", str(run), "--config", str(path), "--workers", "2"]
    writer = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    from binpick.data.store import AttemptStore

    deadline, workers = time.time() + patience(300), []
    while time.time() < deadline and writer.poll() is None:  # until a retraining runs beside the two collectors
        time.sleep(0.3)
        workers = [p for p in _children(writer.pid) if _alive(p)]
        if len(workers) >= 4 and (run / "attempts.sqlite").exists():  # resource tracker, 2 collectors, trainer
            break
    assert len(workers) >= 3, workers
    os.kill(writer.pid, signal.SIGKILL)
    writer.wait()
    deadline = time.time() + patience(10)
    while time.time() < deadline and any(_alive(p) for p in workers):
        time.sleep(0.2)
    assert not [p for p in workers if _alive(p)], "processes of the run outlived their writer"
    with AttemptStore(run / "attempts.sqlite", readonly=True) as store:
        assert len(store) >= 1


@pytest.mark.slow
def test_a_resume_after_a_killed_retraining_retrains_first(tmp_path, monkeypatch):
    from binpick.learn import loop
    from binpick.learn.checkpoints import newest_checkpoint
    from binpick.learn.config import LearnConfig

    learn_config = config.load(LearnConfig, _tiny_config(tmp_path, attempts=12))
    run = tmp_path / "run"

    def killed(*args, **kwargs):
        raise KeyboardInterrupt  # what a kill during the retraining at 6 attempts leaves behind

    monkeypatch.setattr(loop, "retrain", killed)
    with pytest.raises(KeyboardInterrupt):
        _learn(run, learn_config, log=lambda line: None)
    assert newest_checkpoint(run) is None
    monkeypatch.undo()
    messages = []
    _learn(run, learn_config, log=messages.append)
    assert (run / "checkpoints" / "000006" / "model.json").is_file()
    assert any("retraining first" in m for m in messages)
    from binpick.data.store import AttemptStore

    with AttemptStore(run / "attempts.sqlite", readonly=True) as store:
        versions = [a.model_version for a in store.attempts(with_crops=False)]
    assert versions[:6] == [0] * 6 and versions[6:] == [6] * 6  # collected with the model due at 6


@pytest.mark.slow
def test_the_store_remembers_its_configuration_when_config_json_is_gone(tmp_path):
    import dataclasses

    from binpick.data.store import AttemptStore
    from binpick.errors import ConfigError
    from binpick.learn.config import LearnConfig

    learn_config = config.load(LearnConfig, _tiny_config(tmp_path, attempts=6))
    run = tmp_path / "run"
    _learn(run, learn_config, log=lambda line: None)
    with AttemptStore(run / "attempts.sqlite", readonly=True) as store:
        assert store.get_meta("config") == config.to_dict(learn_config)
        assert len(store.get_meta("config_sha256")) == 64
    (run / "config.json").unlink()
    with pytest.raises(ConfigError, match="collected with another configuration.*mode"):
        _learn(run, dataclasses.replace(learn_config, mode="planar", attempts=8), log=lambda line: None)
    assert not (run / "config.json").exists()  # nothing written by the refused resume
    _learn(run, dataclasses.replace(learn_config, attempts=8), log=lambda line: None)  # the same: resumes
    with AttemptStore(run / "attempts.sqlite", readonly=True) as store:
        assert len(store) == 8


@pytest.mark.slow
def test_a_learned_lateral_run_starts_from_a_model_based_run_and_records_its_variants(tmp_path):
    from dataclasses import replace

    from binpick.data.store import AttemptStore
    from binpick.lateral import LEARNED_VARIANTS
    from binpick.learn.config import LearnConfig
    from binpick.learn.schedule import Schedule

    base = config.load(LearnConfig, _tiny_config(tmp_path, attempts=12))
    _learn(tmp_path / "base", base, log=lambda line: None)
    lateral = replace(
        base,
        attempts=18,
        seed=1,
        lateral_variants=LEARNED_VARIANTS,
        start_from=str(tmp_path / "base"),
        schedule=Schedule(random_attempts=0, boltzmann_until=18, retrain_every=6, curriculum=((0, 3),)),
    )
    lines = []
    _learn(tmp_path / "lateral", lateral, log=lines.append)
    assert any("12 attempts copied" in line for line in lines)
    card = json.loads((tmp_path / "lateral" / "checkpoints" / "000018" / "model.json").read_text())
    assert card["network"]["primitives"] == 4 * 6 and [v["name"] for v in card["lateral_variants"]][0] == "model"
    assert card["provenance"]["started_from"].endswith("000012")
    with AttemptStore(tmp_path / "lateral" / "attempts.sqlite", readonly=True) as store:
        attempts = store.attempts()
    copied, new = attempts[:12], attempts[12:]
    assert len(new) == 6 and all("lateral_variant" not in a.controller for a in copied)
    names = {v.name for v in LEARNED_VARIANTS}
    assert all(a.controller["lateral_variant"] in names for a in new)
    assert len({a.controller["lateral_variant"] for a in new}) >= 2  # Boltzmann explores the variants

    start = str(tmp_path / "base" / "checkpoints" / "000012")
    from_model = replace(lateral, attempts=6, start_from=start, model_based_share=1.0)
    lines = []
    _learn(tmp_path / "from-model", from_model, log=lines.append)
    assert any("0 attempts copied" in line for line in lines)
    first = json.loads((tmp_path / "from-model" / "checkpoints" / "000000" / "model.json").read_text())
    assert first["provenance"]["started_from"].endswith("000012") and first["network"]["primitives"] == 4 * 6
    with AttemptStore(tmp_path / "from-model" / "attempts.sqlite", readonly=True) as store:
        new = store.attempts()
    assert len(new) == 6 and all(a.controller["lateral_variant"] == "model" for a in new)
    assert {a.method for a in new} == {"boltzmann"}  # planned with the model it started from, not at random
    shipped = json.loads((tmp_path / "from-model" / "shipped.json").read_text())
    assert shipped["shipped"].endswith("000000") and not shipped["adapted"] and shipped["checks"] == []  # < 50 fresh

    from binpick.learn.ship import ship

    _learn(tmp_path / "from-model", replace(from_model, attempts=12), log=lines.append)  # 000006 meets 6 new attempts
    report = ship(tmp_path / "from-model", replace(from_model, attempts=12), log=lines.append, min_fresh=5)
    judged = {check["checkpoint"]: check for check in report["checks"]}
    check = judged["000006"]  # and 000012 where its validation scenes hold 5 attempts
    assert check["after"] == 6 and check["fresh"] >= 6
    ranks_as_well = check["auc"] is not None and check["start_auc"] is not None and check["auc"] >= check["start_auc"]
    assert check["no_worse"] == ranks_as_well and 0 <= check["lower_loss_share"] <= 1
    good = [name for name, c in sorted(judged.items()) if c["no_worse"]]
    assert report["shipped"].endswith(good[-1] if good else "000000")
    assert json.loads((tmp_path / "from-model" / "shipped.json").read_text())["checks"][0]["checkpoint"] == "000006"


def test_a_collector_plans_each_episode_with_its_lateral_policy_on_one_planner(tmp_path):
    from binpick.cli.learn import simulator_source
    from binpick.lateral import LEARNED_VARIANTS
    from binpick.learn.collector import Collector
    from binpick.learn.config import LearnConfig

    config = LearnConfig(lateral_variants=LEARNED_VARIANTS, model_based_share=0.5)
    first = {p: [e for e in range(100) if config.lateral_policy_for(e) == p][:2] for p in ("learned", "model-based")}
    collector = Collector(config, tmp_path, simulator_source(config))
    interleaved = [(p, first[p][k]) for k in range(2) for p in ("learned", "model-based")]
    planners, rated = set(), []
    for policy, episode in interleaved:
        attempt = next(collector.play_scene(episode, 0))
        planners.add(id(collector.planner))
        result_channels = collector.planner.channels_for(policy).model
        rated.append(len(result_channels))
        assert policy == "learned" or attempt.controller["lateral_variant"] == "model"
    assert rated == [4 * 6, 4, 4 * 6, 4]  # the policy is an argument of each plan ...
    assert len(planners) == 1  # ... so one planner serves both
    with pytest.raises(AttributeError):
        collector.planner.config = collector.planner.config  # settings are fixed when a planner is made


def test_a_share_of_episodes_plans_with_the_model_based_controller():
    from binpick.errors import ConfigError
    from binpick.lateral import LEARNED_VARIANTS
    from binpick.learn.config import LearnConfig

    config = LearnConfig(lateral_variants=LEARNED_VARIANTS, model_based_share=0.3)
    policies = [config.lateral_policy_for(episode) for episode in range(1000)]
    assert 0.25 < policies.count("model-based") / 1000 < 0.35 and set(policies) == {"model-based", "learned"}
    assert policies == [config.lateral_policy_for(episode) for episode in range(1000)]  # reproducible on resume
    assert LearnConfig().lateral_policy_for(5) == "model-based"
    for bad in ({"model_based_share": 1.5, "lateral_variants": LEARNED_VARIANTS}, {"model_based_share": 0.3}):
        with pytest.raises(ConfigError, match="model_based_share"):
            LearnConfig(**bad)


def test_start_from_neither_a_run_nor_a_model_is_refused_in_one_line(tmp_path):
    from binpick.errors import ConfigError
    from binpick.learn.start import start_point

    (tmp_path / "empty").mkdir()
    with pytest.raises(ConfigError, match="neither a run folder with attempts nor a model"):
        start_point(str(tmp_path / "empty"))
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "attempts.sqlite").touch()
    with pytest.raises(ConfigError, match="a run folder without a checkpoint"):
        start_point(str(tmp_path / "run"))
    from binpick.pretrained import model_path

    assert start_point("sim-anycell-v1") == (model_path("sim-anycell-v1"), [])


def test_start_from_a_model_of_other_openings_starts_each_opening_from_the_nearest(tmp_path):
    pytest.importorskip("torch")
    from binpick.learn.config import LearnConfig
    from binpick.learn.run import Run
    from binpick.learn.start import start_from

    # the any-cell model rates six openings (2-10 cm), a run in the default cell four (2.5-7 cm)
    config_ = LearnConfig(attempts=2, start_from="sim-anycell-v1")
    lines = []
    (tmp_path / "run").mkdir()
    run = Run(tmp_path / "run", config_, lines.append, progress_every=25)
    try:
        start_from(run, config_.start_from)
    finally:
        run.store.close()
    assert any("each from the nearest" in line for line in lines)
    card = json.loads((tmp_path / "run" / "checkpoints" / "000000" / "model.json").read_text())
    assert card["primitive_widths"] == [0.025, 0.04, 0.055, 0.07] and card["network"]["primitives"] == 4


def test_variant_labels_are_primitive_major_channels_and_unknown_variants_are_refused():
    from binpick.data.store import Attempt
    from binpick.errors import StoreError
    from binpick.lateral import LEARNED_VARIANTS
    from binpick.learn.windows import windows_from_attempts
    from binpick.model.inputs import InputConfig

    def attempt(primitive, controller):
        crop = np.full((48, 48), 0.01, np.float32)
        return Attempt(
            "s",
            0,
            0,
            0,
            0,
            0,
            0,
            primitive,
            0,
            0,
            0,
            "greedy",
            1,
            0.03,
            controller=controller,
            crop_height=crop,
            crop_color=np.zeros((48, 48, 3), np.uint8),
        )

    rows = [attempt(0, {}), attempt(2, {"lateral_variant": "c+0.2"}), attempt(3, {"lateral_variant": "model"})]
    windows = windows_from_attempts(rows, 32, InputConfig(), LEARNED_VARIANTS)
    assert windows.primitive.tolist() == [0, 2 * 6 + 4, 3 * 6]
    assert windows_from_attempts(rows, 32, InputConfig()).primitive.tolist() == [0, 2, 3]
    with pytest.raises(StoreError, match="tilt"):
        windows_from_attempts([attempt(0, {"lateral_variant": "tilt"})], 32, InputConfig(), LEARNED_VARIANTS)


@pytest.mark.slow
def test_a_distilled_student_rates_closer_to_its_teacher_than_before_training(tmp_path):
    torch = pytest.importorskip("torch")
    from binpick.cli import main
    from binpick.learn.distill import _crops_and_centres, _mse
    from binpick.model.checkpoint import ModelCard, load_checkpoint, save_checkpoint
    from binpick.model.network import GraspNetwork, architecture

    _random_store(tmp_path / "a.sqlite", 40)
    torch.manual_seed(1)
    teacher_config = architecture("fast")
    save_checkpoint(tmp_path / "teacher", GraspNetwork(teacher_config).eval(), ModelCard(teacher_config, rotations=6))
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = main(
            [
                "distill",
                "--teacher",
                str(tmp_path / "teacher"),
                "--store",
                str(tmp_path / "a.sqlite"),
                "--out",
                str(tmp_path / "student"),
                "--steps",
                "150",
                "--json",
            ]
        )
    assert code == 0
    report = json.loads(out.getvalue())
    student, card = load_checkpoint(tmp_path / "student")
    teacher, teacher_card = load_checkpoint(tmp_path / "teacher")
    assert card.network.name == "slim" and card.window_size == teacher_card.window_size == 32
    assert card.rotations == 6 and card.primitive_widths == teacher_card.primitive_widths
    assert report["parameters_student"] < report["parameters_teacher"] / 2
    crops, _ = _crops_and_centres(tmp_path / "a.sqlite", card)
    torch.manual_seed(2)
    untrained = GraspNetwork(card.network).eval()
    assert _mse(teacher, student.eval(), crops) < 0.5 * _mse(teacher, untrained, crops)


@pytest.mark.slow  # a learning run or many plans with the real model: tens of seconds
def test_a_prior_term_keeps_the_rewards_the_data_says_nothing_about_near_the_prior():
    pytest.importorskip("torch")
    import copy

    import torch

    from binpick.learn.train import TrainConfig, train_network
    from binpick.learn.windows import WindowSet
    from binpick.model.network import GraspNetwork, LayerSpec, architecture

    tiny = architecture(
        "fast", layers=(LayerSpec(4, 4, 1, 2), LayerSpec(4, 5), LayerSpec(4, 3, 2), LayerSpec(4, 3, 2), LayerSpec(4, 3))
    )
    rng = np.random.default_rng(0)
    count = 100
    inputs = rng.random((count, 4, 32, 32)).astype(np.float32)
    # Every attempt executed primitive 0 and failed: the data says nothing about primitives 1-3.
    windows = WindowSet(
        inputs, np.zeros(count, np.int64), np.zeros(count, np.float32), np.zeros((count, 2), np.float32),
        np.zeros(count, np.float32), np.array([f"s{i % 20}" for i in range(count)]),
    )  # fmt: skip
    torch.manual_seed(0)
    prior = GraspNetwork(tiny).eval()
    probe = torch.from_numpy(rng.random((64, 4, 32, 32)).astype(np.float32))
    with torch.no_grad():
        before = torch.sigmoid(prior(probe)[:, 1:4]).numpy()
    drift = {}
    for weight in (0.0, 2.0):
        config = TrainConfig(learning_rate=1e-2, steps=25, batch_size=32, prior_weight=weight)
        trained, _ = train_network(windows, tiny, config, copy.deepcopy(prior), prior=prior)
        with torch.no_grad():
            drift[weight] = float(np.abs(torch.sigmoid(trained(probe)[:, 1:4]).numpy() - before).mean())
    assert drift[2.0] < 0.5 * drift[0.0]  # without the term the unrelated channels drift with the shared layers
    few = TrainConfig(steps=600, batch_size=32, max_epochs=2)
    _, report = train_network(windows, tiny, few, copy.deepcopy(prior))
    assert report["steps"] == int(2 * report["train_windows"] / 32) < 600  # two passes over the windows, not 600 steps


class _DepthThousandfoldOff:
    """A cell whose camera gives millimetres where metres are due (the reviewer's misconfigured cell)."""

    def __init__(self, cell):
        self.cell, self.gripper, self.bin = cell, cell.gripper, cell.bin

    def reset(self, seed=None, count=None):
        return self.cell.reset(seed, count)

    def observe(self):
        import dataclasses

        frame = self.cell.observe()
        return dataclasses.replace(frame, depth=frame.depth * 1000.0)

    def execute(self, command):
        return self.cell.execute(command)

    def remaining(self):
        return self.cell.remaining()


@pytest.mark.slow
def test_a_cell_that_never_yields_an_attempt_stops_collecting_with_one_line(tmp_path, monkeypatch):
    pytest.importorskip("mujoco")
    from binpick.cell.source import OneCell
    from binpick.errors import UsageError
    from binpick.learn import collector as collector_module
    from binpick.learn.config import LearnConfig
    from binpick.sim.world import SimCell

    monkeypatch.setattr(collector_module, "MAX_SCENES_WITHOUT_ATTEMPT", 3)
    cell = _DepthThousandfoldOff(SimCell(None, "train", count=2, seed=0))
    collector = collector_module.Collector(LearnConfig(), tmp_path, OneCell(cell))
    for episode in (1, 2):
        assert list(collector.play_scene(episode, 0)) == []
    with pytest.raises(UsageError, match="3 scenes in a row gave no attempt in the cell _DepthThousandfoldOff"):
        list(collector.play_scene(3, 0))
