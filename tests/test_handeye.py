"""Hand-eye calibration: ChArUco photos rendered by MuJoCo at known poses, the camera recovered."""

import csv
import json
import math

import cv2
import numpy as np
import pytest

from binpick.errors import ConfigError, FrameError
from binpick.geometry import invert_transform, make_transform, quaternion_from_matrix, rot_x, rot_y, rot_z
from binpick.handeye import solve_hand_eye


def _flange_poses(rng, count: int, tilt: float = 0.4) -> list[np.ndarray]:
    """Flange poses over the bin, turned about every axis (as a calibration script moves a robot)."""
    poses = []
    for _ in range(count):
        turn = rot_z(rng.uniform(-0.6, 0.6)) @ rot_x(rng.uniform(-tilt, tilt)) @ rot_y(rng.uniform(-tilt, tilt))
        poses.append(make_transform(turn, (0.5 + rng.uniform(-0.08, 0.08), rng.uniform(-0.08, 0.08), 0.3)))
    return poses


def _errors(estimate: np.ndarray, truth: np.ndarray) -> tuple[float, float]:
    """(mm, deg) between two poses."""
    difference = invert_transform(truth) @ estimate
    angle = math.degrees(math.acos(min(1.0, (np.trace(difference[:3, :3]) - 1.0) / 2.0)))
    return 1e3 * float(np.linalg.norm(difference[:3, 3])), angle


@pytest.fixture(scope="module")
def photos():
    pytest.importorskip("mujoco")
    from binpick.sim.board_photos import BoardPhotos

    scene = BoardPhotos()
    rng = np.random.default_rng(3)
    shots = [(T, scene.photo(T, rng)) for T in _flange_poses(rng, 12)]
    yield scene, shots
    scene.close()


def test_twelve_noisy_photos_recover_the_fixed_camera_within_a_millimetre_and_a_tenth_of_a_degree(photos):
    from binpick.handeye import find_board

    scene, shots = photos
    flange, views = [], []
    for T, image in shots:
        try:
            views.append(find_board(image, scene.intrinsics, scene.board))
            flange.append(T)
        except FrameError as error:  # a tilt that shows too little of the board, as calibrate leaves out
            assert "board corners" in str(error)
    assert len(views) >= 10
    result = solve_hand_eye(flange, [view.T_cam_board for view in views], "eye-to-hand")
    millimetres, degrees = _errors(result.T, scene.T_base_cam)
    assert millimetres <= 1.0 and degrees <= 0.1, (millimetres, degrees)
    assert _errors(result.T_board, scene.T_flange_board)[0] <= 2.0  # the board's offset, never given
    assert result.translation_residuals_mm.shape == (len(views),) and result.translation_residuals_mm.max() < 2.0


def test_a_camera_on_the_flange_is_recovered_from_exact_board_poses():
    rng = np.random.default_rng(4)
    T_flange_cam = make_transform(rot_z(0.3) @ rot_x(0.1), (0.03, -0.05, 0.08))
    T_base_board = make_transform(rot_x(math.pi), (0.5, 0.0, 0.0))
    flange = _flange_poses(rng, 10)
    boards = [invert_transform(T @ T_flange_cam) @ T_base_board for T in flange]
    result = solve_hand_eye(flange, boards, "eye-in-hand")
    assert result.name == "T_flange_cam" and max(_errors(result.T, T_flange_cam)) < 1e-3
    assert max(_errors(result.T_board, T_base_board)) < 1e-3


@pytest.mark.parametrize(
    "poses, words",
    [
        (lambda rng: _flange_poses(rng, 2), "needs 3 at least"),
        (lambda rng: [make_transform(rot_z(0.01 * k), (0.5, 0.0, 0.3)) for k in range(8)], "turns by 4.0 deg at most"),
        (lambda rng: [make_transform(rot_z(0.3 * k), (0.5, 0.1 * k, 0.3)) for k in range(8)], "about one axis only"),
    ],
)
def test_a_pose_set_that_cannot_determine_the_camera_is_refused(poses, words):
    flange = poses(np.random.default_rng(0))
    with pytest.raises(ConfigError, match=words):
        solve_hand_eye(flange, flange, "eye-to-hand")


def test_calibrate_writes_the_camera_and_base_pose_and_leaves_out_a_photo_without_the_board(photos, tmp_path, capsys):
    from binpick import config
    from binpick.cli import main

    scene, shots = photos
    with open(tmp_path / "poses.csv", "w", newline="") as handle:
        rows = csv.writer(handle)
        rows.writerow(["photo", "x", "y", "z", "qx", "qy", "qz", "qw"])
        for k, (T, image) in enumerate(shots):
            cv2.imwrite(str(tmp_path / f"{k:02d}.png"), cv2.cvtColor(image, cv2.COLOR_RGB2BGR))
            w, x, y, z = quaternion_from_matrix(T[:3, :3])
            rows.writerow([f"{k:02d}.png", *T[:3, 3], x, y, z, w])
        cv2.imwrite(str(tmp_path / "blank.png"), np.full((480, 640), 200, np.uint8))
        rows.writerow(["blank.png", 0.5, 0.0, 0.3, 0.0, 0.0, 0.0, 1.0])
    config.save(scene.intrinsics, tmp_path / "intrinsics.json")
    T_world_cam = make_transform(np.eye(3), (0.0, 0.0, 0.6))  # the camera in the bin's world, as setup writes it
    (tmp_path / "pose.json").write_text(json.dumps({"T_world_cam": T_world_cam.tolist()}))
    argv = ["calibrate", "--poses", str(tmp_path / "poses.csv"), "--intrinsics", str(tmp_path / "intrinsics.json")]
    argv += ["--pose", str(tmp_path / "pose.json"), "--out", str(tmp_path / "out"), "--json"]
    assert main(argv) == 0
    report = json.loads(capsys.readouterr().out)
    assert len(report["photos"]) >= 10 and str(tmp_path / "blank.png") in [s["photo"] for s in report["skipped"]]
    assert max(_errors(np.array(report["T_base_cam"]), scene.T_base_cam)) <= 1.0
    T_base_world = np.array(json.loads((tmp_path / "out" / "base_pose.json").read_text())["T_base_world"])
    np.testing.assert_allclose(T_base_world @ T_world_cam, np.array(report["T_base_cam"]), atol=1e-9)


def test_a_pose_file_without_its_columns_is_one_line(tmp_path, capsys):
    from binpick.cli import main

    (tmp_path / "poses.csv").write_text("photo,x,y,z\n01.png,0,0,0\n")
    (tmp_path / "K.txt").write_text("600 0 319.5\n0 600 239.5\n0 0 1\n")
    code = main(["calibrate", "--poses", str(tmp_path / "poses.csv"), "--intrinsics", str(tmp_path / "K.txt")])
    message = capsys.readouterr().err.strip()
    assert code == 2 and "the header lacks ['qw', 'qx', 'qy', 'qz']" in message and "\n" not in message
