"""Intrinsics files in every supported format: the same camera from each, and ortho/plan on one frame of each."""

import contextlib
import io
import json

import cv2
import numpy as np
import pytest

from binpick import config
from binpick.camera import Camera, D435_640x480, Intrinsics, look_at
from binpick.camera.files import CAMERA_FORMATS, read_camera_file
from binpick.cli import main
from binpick.errors import FrameError
from binpick.synthetic import SyntheticScene
from cli_runs import setup_then_plan

CAMERA = Intrinsics(640, 480, 386.5, 387.25, 321.5, 238.75)


def write_camera(folder, kind: str, camera: Intrinsics = CAMERA):
    """``camera`` as a file of ``kind`` (one of CAMERA_FORMATS); returns its path."""
    K = [[camera.fx, 0.0, camera.cx], [0.0, camera.fy, camera.cy], [0.0, 0.0, 1.0]]
    if kind == "binpick JSON":
        path = folder / "camera.json"
        path.write_text(json.dumps({**config.to_dict(camera), "depth_unit": "mm"}))
    elif kind == "Open3D PinholeCameraIntrinsic JSON":  # column-major, as Open3D writes it
        path = folder / "open3d.json"
        size = {"width": camera.width, "height": camera.height}
        path.write_text(json.dumps({**size, "intrinsic_matrix": np.array(K).T.ravel().tolist()}))
    elif kind == "ROS CameraInfo YAML":
        path = folder / "camera_info.yaml"
        path.write_text(
            f"image_width: {camera.width}\nimage_height: {camera.height}\ncamera_name: depth\n"
            "camera_matrix:\n  rows: 3\n  cols: 3\n"
            f"  data: {np.ravel(K).tolist()}\ndistortion_model: plumb_bob\n"
            "distortion_coefficients:\n  rows: 1\n  cols: 5\n  data: [0, 0, 0, 0, 0]\n"
        )
    elif kind == "autolab CameraIntrinsics JSON":  # the attributes autolab_core's CameraIntrinsics.save writes
        path = folder / "phoxi.intr"
        fields = {"fx": camera.fx, "fy": camera.fy, "cx": camera.cx, "cy": camera.cy, "skew": 0.0}
        sizes = {"height": camera.height, "width": camera.width}
        path.write_text(
            json.dumps({"_frame": "phoxi", **{f"_{k}": v for k, v in {**fields, **sizes}.items()}, "_K": 0})
        )
    elif kind == "MATLAB meta.mat":  # YCB-Video / GraspNet style: the matrix and counts per metre
        from scipy.io import savemat

        path = folder / "meta.mat"
        savemat(path, {"intrinsic_matrix": np.array(K), "factor_depth": np.array([[1000.0]]), "cls_indexes": [1, 2]})
    else:
        path = folder / "K.txt"
        path.write_text("\n".join(" ".join(str(v) for v in row) for row in K))
    return path


UNIT_NAMED = {"binpick JSON": "mm", "MATLAB meta.mat": 0.001}
"""The formats that name the depth unit, and the unit :func:`write_camera` writes."""


@pytest.mark.parametrize("kind", CAMERA_FORMATS)
def test_every_format_gives_the_same_camera_and_says_which_it_was(kind, tmp_path):
    read = read_camera_file(write_camera(tmp_path, kind), image_shape=(480, 640))
    assert read.intrinsics == CAMERA and read.format == kind
    assert read.depth_unit == UNIT_NAMED.get(kind)


def test_a_ros2_camera_info_message_is_read_too(tmp_path):
    path = tmp_path / "info.yml"
    path.write_text(
        f"height: 480\nwidth: 640\nk: [{CAMERA.fx}, 0, {CAMERA.cx}, 0, {CAMERA.fy}, {CAMERA.cy}, 0, 0, 1]\n"
    )
    assert read_camera_file(path).intrinsics == CAMERA


@pytest.mark.parametrize(
    "name, text, words",
    [
        ("bad.yaml", "image_width: 640\ncamera_matrix: {data: [1, 2]}\n", "9 numbers"),
        ("bad.yaml", "k: [1, 0, 0, 0, 1, 0, 0, 0, 1]\n", "image size"),
        ("bad.yaml", "[unclosed", "YAML"),
        ("bad.json", '{"width": 640, "height": 480, "intrinsic_matrix": "x"}', "9 numbers"),
        ("bad.intr", '{"_fx": 500, "_fy": 500, "_cx": 320, "_cy": 240, "_width": 640}', "_height"),
        ("bad.intr", '{"_fx": 5, "_fy": 5, "_cx": 3, "_cy": 2, "_width": 6, "_height": 4, "_skew": 1}', "skew"),
        ("bad.mat", "not a MAT file", "MATLAB"),
    ],
)
def test_broken_camera_files_are_one_line_frame_errors(tmp_path, name, text, words):
    path = tmp_path / name
    path.write_text(text)
    with pytest.raises(FrameError, match=words):
        read_camera_file(path, (480, 640))


@pytest.fixture(scope="module")
def frame(tmp_path_factory):
    folder = tmp_path_factory.mktemp("frame")
    scene = SyntheticScene.random(np.random.default_rng(5), 6)
    camera = Camera(D435_640x480, look_at((0.0, -0.1, 0.5), (0.0, 0.0, 0.0)))
    rendered = scene.render(camera)
    cv2.imwrite(str(folder / "depth.png"), np.nan_to_num(rendered.depth * 1000.0, nan=0.0).round().astype(np.uint16))
    (folder / "pose.json").write_text(json.dumps({"T_world_cam": camera.T_world_cam.tolist()}))
    config.save(scene.bin, folder / "bin.json")
    return folder


@pytest.mark.parametrize("kind", CAMERA_FORMATS)
def test_plan_reads_each_format_and_reports_it(kind, frame, tmp_path):
    camera = write_camera(tmp_path, kind, D435_640x480)  # the camera the frame was rendered with
    unit = [] if kind in UNIT_NAMED else ["--depth-unit", "mm"]
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = main(
            [
                "plan",
                "--depth",
                str(frame / "depth.png"),
                "--intrinsics",
                str(camera),
                *unit,
                "--pose",
                str(frame / "pose.json"),
                "--bin",
                str(frame / "bin.json"),
                "--model",
                "heuristic",
                "--json",
            ]
        )
    payload = json.loads(out.getvalue())
    assert code == 0 and payload["camera_format"] == kind and payload["grasps"]


def test_without_any_depth_unit_plan_says_where_to_give_one(frame, tmp_path, capsys):
    camera = write_camera(tmp_path, "ROS CameraInfo YAML", D435_640x480)
    code = main(["plan", "--depth", str(frame / "depth.png"), "--intrinsics", str(camera), "--model", "heuristic"])
    message = capsys.readouterr().err
    assert code == 2 and "--depth-unit" in message and "depth_unit" in message


@pytest.mark.parametrize("kind", CAMERA_FORMATS)
def test_setup_then_plan_with_each_format(kind, frame, tmp_path):
    camera = write_camera(tmp_path, kind, D435_640x480)
    unit = [] if kind in UNIT_NAMED else ["--depth-unit", "mm"]
    options = ["--depth", frame / "depth.png", "--intrinsics", camera, *unit]
    _, payload = setup_then_plan(options, tmp_path / "cell", "--model", "heuristic")
    assert payload["camera_format"] == kind and payload["grasps"]


def test_a_mat_file_without_the_matrix_names_what_it_holds(tmp_path):
    from scipy.io import savemat

    savemat(tmp_path / "meta.mat", {"poses": np.eye(4)})
    with pytest.raises(FrameError, match=r"no 'intrinsic_matrix'.*poses"):
        read_camera_file(tmp_path / "meta.mat", (480, 640))
