"""The arm's reach: IK to a grasp's waypoints and the arm's links against the bin (franky-sim's FR3)."""

import json

import numpy as np
import pytest

pytest.importorskip("mink")
pytest.importorskip("franky_sim")

from binpick.cell import GraspCommand  # noqa: E402
from binpick.drivers.reach import ArmReach  # noqa: E402
from binpick.geometry import make_transform, rot_x, rot_z  # noqa: E402
from binpick.planner.waypoints import robot_waypoints  # noqa: E402
from binpick.workspace import Bin  # noqa: E402

NEAR = make_transform(np.eye(3), (0.5, 0.0, 0.1))  # the bin's floor 0.5 m ahead of the base, 0.1 m up


def _problem(bin: Bin, grasp: np.ndarray, T_base_world=NEAR) -> str | None:
    waypoints = robot_waypoints(GraspCommand(grasp, 0.05), T_base_world, bin)["waypoints"]
    return ArmReach("fr3", bin, T_base_world).problem([np.array(w["T_base"]) for w in waypoints])


@pytest.mark.parametrize(
    "bin, grasp, reason",
    [
        (Bin(), make_transform(rot_z(0.3), (0.02, -0.03, 0.02)), None),
        (Bin(), make_transform(rot_x(0.5), (0.1, 0.05, 0.02)), None),  # tilted 29 deg: still in reach
        (Bin(), make_transform(np.eye(3), (2.0, 0.0, 0.02)), "unreachable: the arm's IK does not reach the pre_grasp"),
        (Bin((0.6, 0.5), wall_height=0.5), make_transform(np.eye(3), (0.05, 0.0, 0.02)), "arm_collision: fr3_link"),
    ],
)
def test_a_grasp_is_reachable_out_of_reach_or_blocked_by_the_bin(bin, grasp, reason):
    problem = _problem(bin, grasp)
    assert problem == reason if reason is None else problem.startswith(reason)


def test_plan_with_a_robot_keeps_the_grasps_it_reaches_and_counts_the_others(frame_files, capsys):
    pytest.importorskip("onnxruntime")
    from binpick.cli import main

    files = {
        name: str(frame_files / name) for name in ("depth.png", "color.png", "intrinsics.json", "pose.json", "bin.json")
    }
    argv = ["plan", "--depth", files["depth.png"], "--depth-unit", "mm", "--intrinsics", files["intrinsics.json"]]
    argv += ["--color", files["color.png"]]
    argv += ["--pose", files["pose.json"], "--bin", files["bin.json"], "--robot", "fr3", "--json", "--base-pose"]
    for place, kept in ((NEAR, True), (make_transform(np.eye(3), (1.6, 0.0, 0.1)), False)):
        (frame_files / "base.json").write_text(json.dumps({"T_base_world": place.tolist()}))
        assert main([*argv, str(frame_files / "base.json")]) == 0
        payload = json.loads(capsys.readouterr().out)
        if kept:
            assert payload["grasps"] and all(g["robot"]["reach"] == "ok" for g in payload["grasps"])
        else:
            assert payload["grasps"] == [] and payload["rejections"]["unreachable"] >= 1
    code = main(argv[:-1])  # --robot without --base-pose
    assert code == 2 and "--robot needs --base-pose" in capsys.readouterr().err


def test_a_camera_where_the_arm_must_pass_is_an_obstacle_and_one_above_is_not():
    grasp = make_transform(np.eye(3), (0.0, 0.0, 0.02))
    waypoints = robot_waypoints(GraspCommand(grasp, 0.05), NEAR, Bin())["waypoints"]
    poses = [np.array(w["T_base"]) for w in waypoints]
    for height, blocked in ((0.35, True), (0.9, False)):  # the hand passes through 0.35 m over the floor
        camera = make_transform(rot_x(np.pi), (0.0, 0.0, height))  # looking down at the bin
        problem = ArmReach("fr3", Bin(), NEAR, T_world_cam=camera).problem(poses)
        assert (problem is not None and "touches the camera" in problem) if blocked else problem is None
