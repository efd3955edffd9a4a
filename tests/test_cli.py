"""The real command line, end to end, in a subprocess (as a user or a script would call it)."""

import json
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from binpick import config
from binpick.camera import Camera, D435_640x480, look_at
from binpick.pretrained import model_path
from binpick.synthetic import SyntheticScene
from binpick.workspace import Bin

REALDATA = Path(__file__).resolve().parents[1] / ".." / "shared" / "realdata" / "arc"
FIXTURES = Path(__file__).resolve().parent / "data"


def arc_frame_arguments(camera: int) -> list:
    """Command-line arguments for a real ARC frame (RealSense SR300, 0.1 mm depth, oblique, posed)."""
    stem = REALDATA / "parallel-jaw-grasping_"
    return [
        "--depth",
        f"{stem}input-{camera}.depth.png",
        "--depth-unit",
        "0.1mm",
        "--intrinsics",
        f"{stem}camera-{camera}.intrinsics.txt",
        "--color",
        f"{stem}input-{camera}.color.png",
        "--pose",
        f"{stem}camera-{camera}.pose.txt",
        "--bin",
        FIXTURES / f"arc_camera{camera}_bin.json",
    ]


def binpick(*args, check=True):
    result = subprocess.run(
        [sys.executable, "-m", "binpick", *map(str, args)], capture_output=True, text=True, timeout=300
    )
    if check and result.returncode != 0:
        raise AssertionError(f"binpick {' '.join(map(str, args))} failed ({result.returncode}):\n{result.stderr}")
    return result


def test_help_lists_the_subcommands():
    out = binpick("--help").stdout
    for command in ("info", "demo", "ortho", "sim"):
        assert command in out


def test_info_json_reports_packages_backends_devices():
    info = json.loads(binpick("info", "--json", "--no-torch").stdout)
    assert info["packages"]["numpy"]
    assert set(info["rendering"]) >= {"egl", "osmesa", "raycast"}
    assert info["devices"]["cpu_count"] >= 1


@pytest.mark.slow
def test_imaging_demo_writes_pictures_and_resolved_config(tmp_path):
    result = binpick("demo", "--imaging", "--out", tmp_path / "demo", "--objects", "5", "--json")
    summary = json.loads(result.stdout)
    for name in ("rgb", "depth", "ortho", "rotations", "windows"):
        picture = cv2.imread(summary["files"][name])
        assert picture is not None and picture.size > 0
    resolved = json.loads((tmp_path / "demo" / "config.json").read_text())
    assert resolved["demo"]["objects"] == 5 and resolved["grid"]["window_size"] == 32
    assert 0.5 < summary["known_fraction"] <= 1.0
    assert "[4/4]" in result.stderr  # progress goes to stderr with --json


@pytest.mark.slow
def test_sim_demo_picks_with_the_shipped_model(tmp_path):
    pytest.importorskip("mujoco")
    pytest.importorskip("onnxruntime")
    result = binpick("demo", "--out", tmp_path / "demo", "--objects", "3", "--json")
    summary = json.loads(result.stdout)
    assert summary["target"] == 3 and summary["attempts"] >= summary["successes"]
    assert summary["stopped_because"] in ("target reached", "attempt cap", "no grasp proposed", "bin empty")
    assert "attempt  1:" in result.stderr and "grasp rate" in result.stderr
    assert cv2.imread(summary["files"]["plan"]) is not None
    episode = json.loads((tmp_path / "demo" / "episode.json").read_text())
    assert len(episode["rows"]) == summary["attempts"] + summary["unstable"]


@pytest.fixture
def synthetic_frame(tmp_path):
    return write_frame(tmp_path, SyntheticScene.random(np.random.default_rng(5), 6))


def write_frame(tmp_path, scene):
    """The scene seen from 0.5 m as the files `binpick plan` reads: depth (mm), colour, camera, pose, bin."""
    camera = Camera(D435_640x480, look_at((0.0, -0.1, 0.5), (0.0, 0.0, 0.0)))
    frame = scene.render(camera)
    depth_mm = np.nan_to_num(frame.depth * 1000.0, nan=0.0).round().astype(np.uint16)
    cv2.imwrite(str(tmp_path / "depth.png"), depth_mm)
    cv2.imwrite(str(tmp_path / "color.png"), cv2.cvtColor(frame.color, cv2.COLOR_RGB2BGR))
    config.save(camera.intrinsics, tmp_path / "intrinsics.json")
    (tmp_path / "pose.json").write_text(json.dumps({"T_world_cam": camera.T_world_cam.tolist()}))
    config.save(scene.bin, tmp_path / "bin.json")
    return tmp_path


def frame_options(d) -> list:
    """The options naming the frame files that :func:`write_frame` wrote into ``d``."""
    names = {
        "--depth": "depth.png",
        "--intrinsics": "intrinsics.json",
        "--color": "color.png",
        "--pose": "pose.json",
        "--bin": "bin.json",
    }
    return ["--depth-unit", "mm", *[part for flag, name in names.items() for part in (flag, d / name)]]


def test_ortho_on_a_frame_on_disk(synthetic_frame):
    d = synthetic_frame
    result = binpick(
        "ortho",
        *frame_options(d),
        "--out",
        d / "out",
        "--json",
    )
    payload = json.loads(result.stdout)
    height = np.load(payload["height"])
    assert list(height.shape) == payload["shape"]
    assert payload["known_fraction"] > 0.8
    # Mostly bare floor, which millimetre rounding leaves at 0 +- 1 mm; nothing above the walls.
    assert abs(np.nanmedian(height)) < 0.002
    assert np.nanmax(height) <= 0.08 + 0.002
    resolved = json.loads(Path(payload["config"]).read_text())
    assert resolved["depth_unit"] == "mm" and resolved["bin"]["wall_height"] == 0.08


def test_bad_input_is_one_clear_line_and_exit_code_2(synthetic_frame):
    d = synthetic_frame
    result = binpick(
        "ortho", "--depth", d / "depth.png", "--depth-unit", "m", "--intrinsics", d / "intrinsics.json", check=False
    )
    assert result.returncode == 2
    assert "depth.png" in result.stderr and "integer depth" in result.stderr
    assert "Traceback" not in result.stderr
    missing = binpick(
        "ortho", "--depth", d / "nope.png", "--depth-unit", "mm", "--intrinsics", d / "intrinsics.json", check=False
    )
    assert missing.returncode == 2 and "nope.png" in missing.stderr


@pytest.mark.slow
@pytest.mark.realdata
@pytest.mark.skipif(not REALDATA.is_dir(), reason="../shared/realdata is not here")
@pytest.mark.parametrize("camera", [0, 1])
def test_ortho_on_real_arc_frames(tmp_path, camera):
    result = binpick("ortho", *arc_frame_arguments(camera), "--out", tmp_path, "--json")
    payload = json.loads(result.stdout)
    height = np.load(payload["height"])
    # Oblique, 25-40 % holes in the depth, yet most of the tote is seen, the floor is at ~0 and the
    # objects (whisk, flashlight, scissors) stand a few centimetres above it.
    assert payload["known_fraction"] > 0.8
    assert abs(np.nanmedian(height)) < 0.01
    assert 0.02 < np.nanpercentile(height, 99) < 0.2


@pytest.mark.slow
def test_sim_writes_scene_pictures_config_and_a_grasp_video(tmp_path):
    pytest.importorskip("mujoco")
    gripper = tmp_path / "gripper.json"
    gripper.write_text(json.dumps({"finger_length": 0.09, "primitive_widths": [0.03, 0.06]}))
    result = binpick(
        "sim", "--seed", "2", "--objects", "4", "--gripper", gripper, "--out", tmp_path / "scene", "--video", "--json"
    )
    summary = json.loads(result.stdout)
    assert summary["remaining"] + summary["lost"] == 4
    for name in ("rgb", "depth", "ortho"):
        assert cv2.imread(summary["files"][name]) is not None
    resolved = json.loads((tmp_path / "scene" / "config.json").read_text())
    assert resolved["sim"]["gripper"]["finger_length"] == 0.09  # the user's gripper, written back resolved
    assert resolved["sim"]["gripper"]["palm_height"] == 0.06  # and the defaults it filled in
    if "video" in summary["files"]:
        assert cv2.VideoCapture(summary["files"]["video"]).read()[0]
    bad = tmp_path / "bad_gripper.json"
    bad.write_text(json.dumps({"finger_lenght": 0.09}))
    failed = binpick("sim", "--gripper", bad, "--out", tmp_path / "x", check=False)
    assert failed.returncode == 2 and "finger_lenght" in failed.stderr


def test_plan_prints_valid_json_with_a_grasp_inside_the_bin(synthetic_frame):
    d = synthetic_frame
    result = binpick(
        "plan",
        *frame_options(d),
        "--draw",
        d / "plan.png",
        "--json",
    )
    payload = json.loads(result.stdout)
    assert payload["grasps"], payload["rejections"]
    bin = config.load(__import__("binpick").Bin, d / "bin.json")
    for grasp in payload["grasps"]:
        assert bin.contains(np.array(grasp["T_world_grasp"])[:3, 3][None])[0]
        assert set(grasp["pose_world"]) == {"x", "y", "z", "a", "b", "c"}
    assert cv2.imread(payload["drawing"]) is not None
    assert set(payload["timing_ms"]) == {"processing", "inference", "adaption", "overall"}
    # The resolved planner settings it used, the controller the model was trained with included.
    card = json.loads((model_path("sim-6dof-v8") / "model.json").read_text())
    trained = card["provenance"]["controller"]  # settings added since then: their defaults
    assert {key: payload["planner"]["lateral"][key] for key in trained} == trained
    assert payload["planner"]["network_heights"] == "above_floor" and payload["planner"]["mode"] == "6dof"


@pytest.mark.slow
def test_plan_on_an_empty_bin_says_so(tmp_path):
    d = write_frame(tmp_path, SyntheticScene(Bin(), ()))
    result = binpick(
        "plan",
        *frame_options(d),
        "--json",
    )
    payload = json.loads(result.stdout)
    assert payload["grasps"] == [] and payload["rejections"] == {"bin_looks_empty": 1}
    text = binpick(
        "plan",
        *frame_options(d),
    ).stdout
    assert "bin looks empty" in text


@pytest.mark.slow
@pytest.mark.realdata
@pytest.mark.skipif(not REALDATA.is_dir(), reason="../shared/realdata is not here")
@pytest.mark.parametrize("camera", [0, 1])
def test_plan_on_real_arc_frames(tmp_path, camera):
    result = binpick("plan", *arc_frame_arguments(camera), "--draw", tmp_path / "plan.png", "--json")
    payload = json.loads(result.stdout)
    bin = config.load(__import__("binpick").Bin, FIXTURES / f"arc_camera{camera}_bin.json")
    assert payload["grasps"]
    for grasp in payload["grasps"]:
        assert bin.contains(np.array(grasp["T_world_grasp"])[:3, 3][None])[0]  # in the tote, not on its rim
    assert cv2.imread(payload["drawing"]) is not None


@pytest.mark.slow
def test_timing_json_has_the_table_ii_breakdown():
    pytest.importorskip("torch")
    report = json.loads(binpick("timing", "--repeats", "2", "--json").stdout)
    assert set(report["frames"]) == {"small", "large"} and report["model"] == "sim-6dof-v8"
    for key in ("small/shipped/6dof", "large/shipped-full-grid/planar", "small/paper/6dof", "large/paper/planar"):
        entry = report["configurations"][key]
        for part in ("processing", "inference", "adaption", "overall"):
            assert entry[part]["median"] > 0
    assert not any("shipped-learned" in key for key in report["configurations"])  # v8 rates no variants


@pytest.mark.slow
def test_timing_times_a_learned_lateral_model_with_its_learned_policy_too():
    from binpick.eval.timing import run_timing
    from binpick.pretrained import model_path

    report = run_timing(1, "onnx", str(model_path("sim-lateral-v1")), log=lambda line: None, frames=("small",))
    assert {"small/shipped/6dof", "small/shipped-learned/6dof"} <= set(report["configurations"])
    assert "small/shipped-learned/planar" not in report["configurations"]
    assert report["configurations"]["small/shipped-learned/6dof"]["overall"]["median"] > 0


@pytest.mark.slow
def test_plan_view_saves_a_rerun_recording_with_the_cloud_bin_grasps_and_heatmap(synthetic_frame):
    pytest.importorskip("rerun")
    import os
    import shutil

    from cli_runs import run_json

    d = synthetic_frame
    payload = run_json(["plan", *frame_options(d), "--view", d / "plan.rrd"])
    assert payload["view"] == str(d / "plan.rrd") and payload["grasps"]
    beside = Path(sys.executable).with_name("rerun")  # rerun-sdk's command, in the same environment
    viewer = str(beside) if beside.is_file() else shutil.which("rerun")
    if viewer is None:
        pytest.skip("the rerun command that reads recordings back is not installed")
    printed = subprocess.run(
        [viewer, "rrd", "print", "-v", str(d / "plan.rrd")],
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ, "RERUN_ANALYTICS": "off"},
    )
    assert printed.returncode == 0, printed.stderr
    for entity in ("/world/points", "/world/bin", "/world/camera", "/heatmap"):
        assert entity in printed.stdout
    for rank in range(len(payload["grasps"])):
        assert f"/world/grasps/{rank}" in printed.stdout
    assert "Boxes3D:labels" in printed.stdout and "Points3D:positions" in printed.stdout


def test_timing_times_the_users_own_frame_and_names_the_machine(synthetic_frame):
    from cli_runs import run_json

    report = run_json(
        ["timing", "--repeats", "1", "--synthetic", *frame_options(synthetic_frame), "--gripper", "franka-hand"]
    )
    assert set(report["frames"]) == {"yours"} and report["frames"]["yours"].startswith("your frame: 640x480")
    assert {"yours/shipped/6dof", "yours/shipped/planar"} == set(report["configurations"])
    assert report["configurations"]["yours/shipped/6dof"]["overall"]["median"] > 0
    assert report["machine"]["cores"] >= 1 and report["machine"]["cpu"]
