"""Grasps as a robot executes them: the base frame, the waypoints and the gripper command (``--base-pose``)."""

import json
import math

import numpy as np
import pytest

from binpick.errors import ConfigError
from binpick.geometry import make_transform, rot_z
from binpick.planner.waypoints import WaypointConfig
from binpick.synthetic import SyntheticScene
from cli_runs import run_json
from test_cli import frame_options, write_frame

T_BASE_WORLD = make_transform(rot_z(math.pi / 2), (0.55, -0.1, 0.12))
"""The bin's frame 55 cm in front of a robot's base, turned a quarter, on a 12 cm table."""


def test_every_grasp_comes_in_the_base_frame_with_its_waypoints(tmp_path):
    files = write_frame(tmp_path, SyntheticScene.random(np.random.default_rng(5), 6))
    (tmp_path / "base.json").write_text(json.dumps({"T_base_world": T_BASE_WORLD.tolist()}))
    plan = run_json(["plan", *frame_options(files), "--model", "heuristic", "--base-pose", tmp_path / "base.json"])
    bin_wall = plan["bin"]["wall_height"]
    assert plan["grasps"]
    for grasp in plan["grasps"]:
        robot, T_world_grasp = grasp["robot"], np.array(grasp["T_world_grasp"])
        np.testing.assert_allclose(robot["T_base_grasp"], T_BASE_WORLD @ T_world_grasp, atol=1e-9)
        poses = {w["name"]: np.linalg.inv(T_BASE_WORLD) @ np.array(w["T_base"]) for w in robot["waypoints"]}
        assert list(poses) == ["pre_grasp", "grasp", "lift", "retreat"]
        # pre-grasp 10 cm back along the approach; lift 12 cm straight up; retreat above the rim; orientation kept
        np.testing.assert_allclose(
            poses["pre_grasp"][:3, 3] - T_world_grasp[:3, 3], 0.10 * T_world_grasp[:3, 2], atol=1e-9
        )
        np.testing.assert_allclose(poses["lift"][:3, 3] - T_world_grasp[:3, 3], [0.0, 0.0, 0.12], atol=1e-9)
        assert poses["retreat"][2, 3] >= max(bin_wall + 0.05, T_world_grasp[2, 3] + 0.12) - 1e-9
        for pose in poses.values():
            np.testing.assert_allclose(pose[:3, :3], T_world_grasp[:3, :3], atol=1e-9)
        assert robot["gripper"] == {"opening": grasp["width"], "speed": 0.1, "force": 30.0}


def test_without_a_base_pose_nothing_changes_and_bad_settings_are_one_line(tmp_path):
    files = write_frame(tmp_path, SyntheticScene.random(np.random.default_rng(5), 6))
    assert "robot" not in run_json(["plan", *frame_options(files), "--model", "heuristic"])["grasps"][0]
    with pytest.raises(ConfigError, match="standoff must be >= 0"):
        WaypointConfig(standoff=-0.1)


def test_a_plan_goes_into_a_ros2_bag_that_reads_back(tmp_path):
    pytest.importorskip("rosbags")
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    files = write_frame(tmp_path, SyntheticScene.random(np.random.default_rng(5), 6))
    (tmp_path / "base.json").write_text(json.dumps({"T_base_world": T_BASE_WORLD.tolist()}))
    options = [*frame_options(files), "--model", "heuristic", "--base-pose", tmp_path / "base.json"]
    plan = run_json(["plan", *options, "--ros-bag", tmp_path / "plan_bag"])
    with AnyReader([tmp_path / "plan_bag"], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as reader:
        read = {c.topic: reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages()}
    poses = read["/binpick/grasps"]
    assert poses.header.frame_id == "base" and len(poses.poses) == len(plan["grasps"])
    best = np.array(plan["grasps"][0]["robot"]["T_base_grasp"])
    assert [poses.poses[0].position.x, poses.poses[0].position.y, poses.poses[0].position.z] == pytest.approx(
        best[:3, 3]
    )
    assert len(read["/binpick/markers"].markers) == len(plan["grasps"])
