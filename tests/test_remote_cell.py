"""A cell in another process over HTTP (binpick.cell.remote), driven by the real learning loop."""

import json
import os
import socket
import subprocess
import sys

import numpy as np
import pytest

from binpick.cell import GraspCommand, GraspOutcome
from binpick.errors import UsageError
from binpick.geometry import make_transform

pytestmark = pytest.mark.slow  # each test starts a simulated cell in a server process

TOKEN = "a-test-token-of-some-length"

SERVER = """
import sys
from binpick.cell.remote import cell_server
from binpick.sim.world import SimCell
server = cell_server(SimCell(count=2, seed=5), port=0)
print(server.server_port, flush=True)
server.serve_forever()
"""


@pytest.fixture()
def served_cell():
    pytest.importorskip("mujoco")
    server = subprocess.Popen(
        [sys.executable, "-c", SERVER],
        stdout=subprocess.PIPE,
        text=True,
        env={**os.environ, "MUJOCO_GL": "egl", "BINPICK_CELL_TOKEN": TOKEN},
    )
    try:
        port = int(server.stdout.readline())
        yield f"http://127.0.0.1:{port}"
    finally:
        server.kill()
        server.wait()


def test_a_served_cell_observes_resets_and_executes_like_the_local_one(served_cell):
    from binpick.cell.remote import RemoteCell
    from binpick.sim.world import SimCell

    remote, local = RemoteCell(served_cell, token=TOKEN), SimCell(count=2, seed=5)
    assert remote.gripper == local.gripper and remote.bin == local.bin
    np.testing.assert_array_equal(remote.bin.T_world_bin, local.bin.T_world_bin)
    assert remote.reset(9, 3) == local.reset(9, 3) == 3
    mine, theirs = local.observe(), remote.observe()
    np.testing.assert_array_equal(theirs.depth, mine.depth)
    np.testing.assert_array_equal(theirs.color, mine.color)
    np.testing.assert_array_equal(theirs.camera.T_world_cam, mine.camera.T_world_cam)
    outcome = remote.execute(GraspCommand(make_transform(np.eye(3), [0.0, 0.0, 0.03]), 0.04))
    assert isinstance(outcome, GraspOutcome) and outcome.reward in (0, 1) and outcome.duration > 0
    assert remote.remaining() <= 3 - outcome.reward


def test_a_failing_cell_and_an_absent_one_are_one_line_errors(served_cell):
    from binpick.cell.remote import RemoteCell

    remote = RemoteCell(served_cell, token=TOKEN)
    with pytest.raises(UsageError, match="refused /execute.*4x4"):
        remote._call("POST", "/execute", {"T_world_grasp": [[1, 0], [0, 1]], "width": 0.04})
    with pytest.raises(UsageError, match="cannot reach the cell"):
        RemoteCell("http://127.0.0.1:9", timeout=2, token=TOKEN)


def test_the_cell_moves_only_for_its_token_and_only_inside_its_bin(served_cell):
    from binpick.cell.remote import RemoteCell

    for token in ("", "not-the-right-token-at-all"):  # "": no header sent
        with pytest.raises(UsageError, match="refused /describe: missing or wrong token.*BINPICK_CELL_TOKEN"):
            RemoteCell(served_cell, token=token)
    remote = RemoteCell(served_cell, token=TOKEN)
    far_and_below = make_transform(np.eye(3), [2.0, 0.0, -0.5])  # the reviewer's pose: 2 m away, under the floor
    with pytest.raises(UsageError, match="outside the bin's box"):
        remote.execute(GraspCommand(remote.bin.T_world_bin @ far_and_below, 0.04))
    with pytest.raises(UsageError, match="width 0.5 m is not in"):
        remote.execute(GraspCommand(remote.bin.T_world_bin, 0.5))


def test_an_idle_connection_does_not_block_the_cell(served_cell):
    from binpick.cell.remote import RemoteCell

    host, port = served_cell.removeprefix("http://").split(":")
    with socket.create_connection((host, int(port))) as idle:  # connects, sends nothing
        idle.sendall(b"POST /reset HTTP/1.1\r\n")  # and stops half-way through its request
        assert RemoteCell(served_cell, timeout=30, token=TOKEN).remaining() is not None


def test_a_cell_server_is_not_made_without_a_token(monkeypatch):
    from binpick.cell.remote import cell_server

    monkeypatch.delenv("BINPICK_CELL_TOKEN", raising=False)
    monkeypatch.delenv("BINPICK_CELL_TOKEN_FILE", raising=False)
    with pytest.raises(UsageError, match="a remote cell moves a robot: set BINPICK_CELL_TOKEN"):
        cell_server(object(), port=0)


def test_the_learning_loop_trains_on_a_cell_in_another_process(served_cell, tmp_path):
    pytest.importorskip("torch")
    from binpick import config
    from binpick.data.store import AttemptStore
    from binpick.gripper import ANY_GRIPPER_WIDTHS
    from binpick.learn.config import TRAINING_SEED_OFFSET, LearnConfig
    from binpick.learn.schedule import Schedule
    from binpick.learn.train import TrainConfig
    from binpick.model.network import LayerSpec, architecture

    tiny = architecture(
        "fast", layers=(LayerSpec(4, 4, 1, 2), LayerSpec(4, 5), LayerSpec(4, 3, 2), LayerSpec(4, 3, 2), LayerSpec(4, 3))
    )
    learn_config = LearnConfig(
        attempts=8,
        network=tiny,
        rotations=6,
        train=TrainConfig(steps=5, batch_size=8),
        schedule=Schedule(random_attempts=4, boltzmann_until=6, retrain_every=4, curriculum=((0, 2),)),
    )
    path = config.save(learn_config, tmp_path / "learn.json")
    run = tmp_path / "run"
    command = [sys.executable, "-m", "binpick", "learn", "--out", str(run), "--config", str(path), "--json"]
    command += ["--cell", "binpick.cell.remote:from_env"]
    done = subprocess.run(
        command,
        capture_output=True,
        text=True,
        timeout=600,
        env={**os.environ, "BINPICK_CELL_URL": served_cell, "BINPICK_CELL_TOKEN": TOKEN},
    )
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["attempts"] == 8
    with AttemptStore(run / "attempts.sqlite", readonly=True) as store:
        attempts = store.attempts(with_crops=False)
    assert [a.scene_seed - TRAINING_SEED_OFFSET for a in attempts][0] == attempts[0].episode  # the loop's seeds
    card = json.loads((run / "checkpoints" / "000008" / "model.json").read_text())
    assert card["primitive_widths"] == list(ANY_GRIPPER_WIDTHS)
    assert json.loads((run / "config.json").read_text())["cell"] == "binpick.cell.remote:from_env"
    # Without the address: one line, exit 2.
    env = {k: v for k, v in os.environ.items() if k != "BINPICK_CELL_URL"}
    elsewhere = [*command[:5], str(tmp_path / "other"), *command[6:]]
    missing = subprocess.run(elsewhere, capture_output=True, text=True, timeout=120, env=env)
    assert missing.returncode == 2 and "BINPICK_CELL_URL" in missing.stderr and "Traceback" not in missing.stderr


@pytest.mark.parametrize(
    "fields, words",
    [
        ({"reward": 2}, "reward must be 0 or 1"),
        ({"reward": 0.5}, "reward must be 0 or 1"),
        ({"final_width": float("nan")}, "final_width must be a finite number"),
        ({"collisions": "wall"}, "collisions must be a tuple"),
        ({"collisions": ("ceiling",)}, "collisions must be a tuple"),
        ({"objects_lifted": -1}, "objects_lifted must be a whole number"),
        ({"unstable": "no"}, "unstable must be true or false"),
    ],
)
def test_a_cell_reply_that_is_no_grasp_outcome_is_refused_before_it_is_stored(fields, words):
    from binpick.cell.protocol import GraspOutcome
    from binpick.errors import ConfigError

    with pytest.raises(ConfigError, match=words):
        GraspOutcome(**{"reward": 1, "final_width": 0.02, **fields})


def test_a_remote_reply_with_fields_no_outcome_has_is_one_line(monkeypatch):
    from binpick.cell.protocol import GraspCommand
    from binpick.cell.remote import RemoteCell
    from binpick.errors import ConfigError

    cell = RemoteCell.__new__(RemoteCell)  # no server: its reply is given
    cell.url = "http://127.0.0.1:1"
    monkeypatch.setattr(
        cell, "_call", lambda *args: {"reward": 1, "final_width": 0.02, "collisions": [], "teleported": True}
    )
    with pytest.raises(ConfigError, match="teleported"):
        cell.execute(GraspCommand(np.eye(4), 0.04))
