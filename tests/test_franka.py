"""The Franka driver against franky-sim: a simulator that speaks the robot's own network protocol."""

import math

import numpy as np
import pytest

pytestmark = pytest.mark.slow  # an arm simulated at 1 kHz, moving at a fifth of its limits

pytest.importorskip("franky")
pytest.importorskip("franky_sim")

from binpick.cell import GraspCommand  # noqa: E402
from binpick.drivers.franka import R_GRASP_FLANGE_TCP, FrankaCell  # noqa: E402
from binpick.geometry import make_transform, rot_z  # noqa: E402
from binpick.workspace import Bin  # noqa: E402

T_BASE_WORLD = make_transform(np.eye(3), (0.5, 0.0, 0.1))  # the bin's floor 0.5 m ahead, 0.1 m up


@pytest.fixture(scope="module")
def franka_host():
    from franky_sim import SimulationServer
    from franky_sim.mujoco_simulator import MujocoSimulator

    with MujocoSimulator(enable_visualization=False) as sim:
        robot = sim.add_robot()
        with SimulationServer(sim) as server:
            server.run_async()
            yield robot.hostname


def _tcp(cell) -> np.ndarray:
    return np.array(cell.robot.current_cartesian_state.pose.end_effector_pose.matrix)


def test_a_grasp_drives_the_arm_to_its_pose_and_an_unreachable_one_is_refused_before_it_moves(franka_host):
    cell = FrankaCell(franka_host, camera=lambda: None, bin=Bin(), T_base_world=T_BASE_WORLD)
    grasp = make_transform(rot_z(0.3), (0.02, -0.03, 0.02))
    outcome = cell.execute(GraspCommand(grasp, 0.05))
    reached = np.array(outcome.details["T_base_tcp_at_grasp"])
    expected = T_BASE_WORLD @ grasp @ make_transform(R_GRASP_FLANGE_TCP, np.zeros(3))
    assert np.linalg.norm(reached[:3, 3] - expected[:3, 3]) < 0.002
    turned = math.degrees(math.acos(min(1.0, (np.trace(expected[:3, :3].T @ reached[:3, :3]) - 1) / 2)))
    assert turned < 1.0
    assert outcome.reward == 0 and outcome.final_width < 0.003  # franky-sim's world holds nothing to grasp
    before = _tcp(cell)
    far = cell.execute(GraspCommand(make_transform(np.eye(3), (2.0, 0.0, 0.02)), 0.05))
    assert far.reward == 0 and far.details["error"].startswith("unreachable: the pre_grasp pose")
    np.testing.assert_allclose(_tcp(cell), before, atol=1e-3)  # the arm did not move


def test_the_episode_loop_plans_on_the_cell_s_frame_and_the_arm_executes(franka_host):
    from binpick.camera import Camera, D435_640x480, look_at
    from binpick.eval.episode import run_episode
    from binpick.model.backend import load_reward_model
    from binpick.planner import Planner
    from binpick.planner.policy import PlannerPolicy
    from binpick.synthetic import SyntheticScene

    scene = SyntheticScene.random(np.random.default_rng(1), 8)
    frame = scene.render(Camera(D435_640x480, look_at((0.0, 0.0, 0.45), (0.0, 0.0, 0.0))))
    cell = FrankaCell(franka_host, camera=lambda: frame, bin=scene.bin, T_base_world=T_BASE_WORLD)
    planner = Planner(load_reward_model("sim-6dof-v8"), cell.gripper, scene.bin)
    outcomes = []
    policy = PlannerPolicy(planner, np.random.default_rng(0))
    result = run_episode(cell, policy, n=1, m=1, seed=0, max_attempts=2, on_attempt=lambda _, o: outcomes.append(o))
    assert result.attempts == 2 and result.successes == 0  # nothing in franky-sim's world to hold
    assert all("T_base_tcp_at_grasp" in outcome.details for outcome in outcomes)  # each executed on the arm


CAMERA = """
import numpy as np
from binpick.camera import Camera, D435_640x480, look_at
from binpick.synthetic import SyntheticScene

def camera():
    scene = SyntheticScene.random(np.random.default_rng(1), 8)
    frame = scene.render(Camera(D435_640x480, look_at((0.0, 0.0, 0.45), (0.0, 0.0, 0.0))))
    return lambda: frame
"""


def test_binpick_learn_drives_the_arm_through_the_cell_the_environment_names(franka_host, tmp_path):
    import json
    import os
    import subprocess
    import sys

    from binpick import config
    from binpick.data.store import AttemptStore
    from test_learn import _tiny_config

    (tmp_path / "franka_camera.py").write_text(CAMERA)
    config.save(Bin(), tmp_path / "bin.json")
    (tmp_path / "base.json").write_text(json.dumps({"T_base_world": T_BASE_WORLD.tolist()}))
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(tmp_path), os.environ.get("PYTHONPATH", "")]),
        "BINPICK_FRANKA_HOST": franka_host,
        "BINPICK_CAMERA": "franka_camera:camera",
        "BINPICK_BIN": str(tmp_path / "bin.json"),
        "BINPICK_BASE_POSE": str(tmp_path / "base.json"),
    }
    run = tmp_path / "run"
    command = [sys.executable, "-m", "binpick", "learn", "--out", str(run), "--config", str(_tiny_config(tmp_path, 2))]
    command += ["--cell", "binpick.drivers.franka:from_env", "--json"]
    done = subprocess.run(command, capture_output=True, text=True, timeout=600, env=env)
    assert done.returncode == 0, done.stderr
    with AttemptStore(run / "attempts.sqlite", readonly=True) as store:
        attempts = store.attempts(with_crops=False)
    assert len(attempts) == 2 and all(a.reward == 0 for a in attempts)  # executed by the arm; nothing there
    del env["BINPICK_CAMERA"]
    missing = subprocess.run([*command[:5], str(tmp_path / "other"), *command[6:]], capture_output=True, text=True,
                             timeout=120, env=env)  # fmt: skip
    assert missing.returncode == 2 and "needs BINPICK_CAMERA" in missing.stderr
