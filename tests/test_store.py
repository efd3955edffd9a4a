"""The attempt store: round trip, crash safety under kill -9, concurrent reading, clear errors."""

import os
import signal
import sqlite3
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from binpick.data.store import SCHEMA_VERSION, Attempt, AttemptStore, StoreError


def attempt(i: int, crop: bool = True) -> Attempt:
    rng = np.random.default_rng(i)
    height = rng.uniform(0, 0.05, (48, 48)).astype(np.float32)
    height[0, 0] = np.nan
    return Attempt(
        scene_id=f"s{i // 3}",
        scene_seed=i // 3,
        episode=i // 3,
        step=i % 3,
        x=0.01 * i,
        y=-0.01,
        a=0.3,
        primitive=i % 4,
        z=0.02,
        b=0.1,
        c=-0.2,
        method="boltzmann",
        reward=i % 2,
        final_width=0.03,
        estimated_reward=0.7,
        method_params={"temperature": 0.5},
        controller={"beta": 0.1},
        timings={"execute": 0.2},
        collisions=["object"],
        object_count=5,
        crop_height=height if crop else None,
        crop_color=rng.integers(0, 255, (48, 48, 3), dtype=np.uint8) if crop else None,
    )


def test_round_trip_summary_validate_and_export(tmp_path):
    path = tmp_path / "attempts.sqlite"
    with AttemptStore(path, create=True) as store:
        for i in range(7):
            store.add(attempt(i, crop=i != 3))
        store.set_meta("config", {"a": 1})
    with AttemptStore(path) as store:
        assert len(store) == 7 and store.get_meta("config") == {"a": 1}
        rows = store.attempts()
        original = attempt(5)
        assert (
            rows[5].x == original.x
            and rows[5].method_params == {"temperature": 0.5}
            and rows[5].collisions == ["object"]
        )
        np.testing.assert_allclose(rows[5].crop_height, original.crop_height, atol=1e-4, equal_nan=True)  # float16
        np.testing.assert_array_equal(rows[5].crop_color, original.crop_color)
        assert rows[3].crop_height is None
        assert store.validate()["integrity"] == "ok"
        assert store.summary()["successes"] == 3
        exported = np.load(store.export(tmp_path / "attempts.npz"))
        assert exported["reward"].shape == (7,) and exported["crop_height"].shape == (6, 48, 48)


WRITER = textwrap.dedent("""
    import sys
    sys.path.insert(0, {tests!r})
    from test_store import attempt
    from binpick.data.store import AttemptStore
    store = AttemptStore({path!r}, create=True)
    for i in range(100000):
        store.add(attempt(i))
        print(i, flush=True)
""")


def test_kill_9_mid_write_keeps_every_committed_attempt_and_readers_see_them(tmp_path):
    path = tmp_path / "attempts.sqlite"
    code = WRITER.format(tests=os.path.dirname(__file__), path=str(path))
    child = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    committed = -1
    read_while_writing = []
    deadline = time.time() + 60
    while committed < 60 and time.time() < deadline:
        committed = int(child.stdout.readline())
        if committed in (20, 40):
            with AttemptStore(path, readonly=True) as reader:  # a trainer reading while the collector writes
                read_while_writing.append(len(reader))
    os.kill(child.pid, signal.SIGKILL)
    child.wait()
    assert committed >= 60
    assert read_while_writing[0] >= 21 and read_while_writing[1] >= 41
    with AttemptStore(path) as store:
        assert len(store) >= committed + 1  # nothing committed was lost (at most the one in flight)
        assert store.validate()["integrity"] == "ok"
        assert [a.id for a in store.attempts(with_crops=False)] == list(range(1, len(store) + 1))


def test_foreign_files_other_versions_and_missing_files_are_refused(tmp_path):
    (tmp_path / "notes.txt").write_text("hello")
    with pytest.raises(StoreError, match="notes.txt: not a binpick attempt store"):
        AttemptStore(tmp_path / "notes.txt")
    other = sqlite3.connect(tmp_path / "other.sqlite")
    other.execute("CREATE TABLE t (x)")
    other.commit()
    other.close()
    with pytest.raises(StoreError, match="SQLite file of something else"):
        AttemptStore(tmp_path / "other.sqlite")
    path = tmp_path / "old.sqlite"
    AttemptStore(path, create=True).close()
    raw = sqlite3.connect(path)
    raw.execute(f"PRAGMA user_version = {SCHEMA_VERSION + 1}")
    raw.commit()
    raw.close()
    with pytest.raises(StoreError, match=f"schema version {SCHEMA_VERSION + 1}"):
        AttemptStore(path)
    with pytest.raises(StoreError, match="no such attempt store"):
        AttemptStore(tmp_path / "missing.sqlite")


def test_a_second_writer_is_told_the_store_is_locked(tmp_path):
    path = tmp_path / "attempts.sqlite"
    first = AttemptStore(path, create=True)
    first.connection.execute("BEGIN IMMEDIATE")  # a writer in the middle of a transaction
    second = AttemptStore(path, timeout=0.2)
    with pytest.raises(StoreError, match="locked by another writer"):
        second.add(attempt(0))
    first.connection.execute("ROLLBACK")
    assert len(second) == 0
    second.add(attempt(0))
    assert len(first) == 1


def test_a_full_disk_gives_a_clear_error_and_leaves_the_store_as_it_was(tmp_path):
    path = tmp_path / "attempts.sqlite"
    store = AttemptStore(path, create=True)
    store.add(attempt(0))
    pages = store.connection.execute("PRAGMA page_count").fetchone()[0]
    store.connection.execute(f"PRAGMA max_page_count = {pages + 1}")  # the disk is now (nearly) full
    with pytest.raises(StoreError, match="disk is full"):
        for i in range(1, 50):
            store.add(attempt(i))
    count = len(store)
    store.close()
    with AttemptStore(path) as again:
        assert len(again) == count and again.validate()["integrity"] == "ok"


@pytest.mark.parametrize(
    "damage, words",
    [
        ("DELETE FROM attempts WHERE id = 3", "gap"),
        (
            "INSERT INTO attempts (scene_id, episode, step, reward) "
            "SELECT scene_id, episode, step, reward FROM attempts WHERE id = 2",
            "stored twice",
        ),
        ("UPDATE attempts SET reward = NULL WHERE id = 4", "reward"),
        ("UPDATE attempts SET controller = '{not json' WHERE id = 5", "JSON"),
        ("UPDATE attempts SET x = NULL WHERE id = 6", "non-finite action"),  # how SQLite stores a NaN
        ("UPDATE attempts SET final_width = 'wide' WHERE id = 6", "non-finite action or width"),
        ("UPDATE attempts SET primitive = 99 WHERE id = 7", "primitive outside the run's"),
        ("UPDATE attempts SET primitive = NULL WHERE id = 7", "primitive outside the run's"),
        ("UPDATE attempts SET collisions = '\"wall\"' WHERE id = 2", "collisions that are not a list"),
        ("UPDATE attempts SET mode = NULL WHERE id = 2", "mode"),
    ],
)
def test_validate_names_damaged_rows(tmp_path, damage, words):
    path = tmp_path / "a.sqlite"
    with AttemptStore(path, create=True) as store:
        for i in range(8):
            store.add(attempt(i))
        assert store.validate()["integrity"] == "ok"
    connection = sqlite3.connect(path)
    connection.execute(damage)
    connection.commit()
    connection.close()
    with AttemptStore(path, readonly=True) as store, pytest.raises(StoreError, match=words):
        store.validate()


@pytest.mark.parametrize(
    "change, words",
    [
        ({"reward": 2}, "reward must be 0 or 1"),
        ({"reward": 0.5}, "reward must be 0 or 1"),
        ({"final_width": float("nan")}, "final_width must be a finite number"),
        ({"z": float("inf")}, "z must be a finite number"),
        ({"primitive": None}, "primitive must be a whole number"),
        ({"collisions": "wall"}, "collisions must be a list"),
        ({"mode": "5dof"}, "mode must be 6dof or planar"),
    ],
)
def test_an_attempt_that_validate_would_reject_is_never_stored(tmp_path, change, words):
    import dataclasses

    with AttemptStore(tmp_path / "a.sqlite", create=True) as store:
        store.add(attempt(0))
        with pytest.raises(StoreError, match=f"refused to store attempt s0/1: {words}"):
            store.add(dataclasses.replace(attempt(1), **change))
        assert len(store) == 1 and store.validate()["integrity"] == "ok"


def test_a_second_learn_on_the_same_run_is_refused_and_partial_checkpoints_are_swept(tmp_path):
    from binpick.cli.learn import simulator_source
    from binpick.errors import UsageError
    from binpick.learn.config import LearnConfig
    from binpick.learn.loop import learn
    from binpick.learn.run_lock import run_lock

    partial = tmp_path / "checkpoints" / ".partial-000200-123"
    partial.mkdir(parents=True)
    messages = []
    with run_lock(tmp_path, log=messages.append):  # as a running binpick learn holds it
        assert not partial.exists() and "unfinished" in messages[0]
        holder = subprocess.run(
            [
                sys.executable,
                "-c",
                "from binpick.learn.run_lock import run_lock\n"
                f"with run_lock(__import__('pathlib').Path({str(tmp_path)!r})): pass",
            ],
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert holder.returncode != 0 and "another binpick learn is running" in holder.stderr
        assert str(os.getpid()) in holder.stderr
        with pytest.raises(UsageError, match="another binpick learn"):
            learn(tmp_path, LearnConfig(attempts=1), simulator_source(LearnConfig(attempts=1)))
        (tmp_path / ".lock").unlink()  # deleted from under the running writer ...
        with pytest.raises(UsageError, match="another binpick learn"), run_lock(tmp_path):  # ... lets nobody in
            pass
    with run_lock(tmp_path):  # released with the block (and by the OS when a holder dies)
        pass


def test_a_new_store_appears_with_its_schema_so_a_polling_reader_never_sees_an_empty_file(tmp_path, monkeypatch):
    import binpick.data.store as store_module

    path = tmp_path / "run" / "attempts.sqlite"
    path.parent.mkdir()
    renames = []
    real_replace = store_module.os.replace

    def replace_and_check(source, target):
        assert not Path(target).exists(), "the store was visible before its schema was written"
        with AttemptStore(source, readonly=True) as partial:  # raises if the schema is missing
            assert len(partial) == 0
        renames.append(target)
        real_replace(source, target)

    monkeypatch.setattr(store_module.os, "replace", replace_and_check)
    with AttemptStore(path, create=True) as store:
        assert len(store) == 0
    assert renames == [path]
    assert sorted(p.name for p in path.parent.iterdir() if not p.name.endswith(("-wal", "-shm"))) == ["attempts.sqlite"]
    with AttemptStore(path, readonly=True) as reader:
        assert len(reader) == 0
