import json

import cv2
import numpy as np
import pytest

from binpick import config
from binpick.camera import D435_640x480, DepthUnitError, Intrinsics
from binpick.config import ConfigError
from binpick.frame import FrameWarning, load_frame, read_intrinsics, read_pose
from binpick.geometry import Pose
from binpick.workspace import Bin


@pytest.fixture
def files(tmp_path):
    depth_mm = np.full((480, 640), 450, dtype=np.uint16)
    depth_mm[:10] = 0
    cv2.imwrite(str(tmp_path / "depth.png"), depth_mm)
    np.save(tmp_path / "depth.npy", depth_mm.astype(np.float32) / 1000.0)
    np.savez(tmp_path / "depth.npz", depth=depth_mm)
    color = np.zeros((480, 640, 3), dtype=np.uint8)
    color[..., 0] = 255  # red in RGB
    cv2.imwrite(str(tmp_path / "color.png"), cv2.cvtColor(color, cv2.COLOR_RGB2BGR))
    cv2.imwrite(str(tmp_path / "color.jpg"), cv2.cvtColor(color, cv2.COLOR_RGB2BGR))
    (tmp_path / "intrinsics.json").write_text(json.dumps(config.to_dict(D435_640x480)))
    (tmp_path / "K.json").write_text(json.dumps({"width": 640, "height": 480, "K": D435_640x480.K.tolist()}))
    np.savetxt(tmp_path / "K.txt", D435_640x480.K)
    pose = Pose(0.1, 0.0, 0.5, 0.2, 3.0, 0.0).to_matrix()
    (tmp_path / "pose.json").write_text(json.dumps({"T_world_cam": pose.tolist()}))
    np.savetxt(tmp_path / "pose.txt", pose)
    return tmp_path


@pytest.mark.parametrize("depth, unit", [("depth.png", "mm"), ("depth.npy", "m"), ("depth.npz", "mm")])
@pytest.mark.parametrize("intrinsics", ["intrinsics.json", "K.json", "K.txt"])
def test_frames_load_from_every_supported_format(files, depth, unit, intrinsics):
    frame = load_frame(files / depth, files / intrinsics, unit, files / "color.png", files / "pose.json")
    assert frame.depth.dtype == np.float32 and frame.depth.shape == (480, 640)
    np.testing.assert_allclose(np.nanmedian(frame.depth), 0.45, rtol=1e-6)
    assert np.isnan(frame.depth[:10]).all()
    assert frame.camera.intrinsics == D435_640x480
    assert tuple(frame.color[0, 0]) == (255, 0, 0)
    np.testing.assert_allclose(frame.camera.T_world_cam, read_pose(files / "pose.txt"), atol=1e-9)


def test_jpeg_colour_loads(files):
    frame = load_frame(files / "depth.png", files / "intrinsics.json", "mm", files / "color.jpg")
    assert frame.color.shape == (480, 640, 3) and frame.color[..., 0].mean() > 240


def test_a_colour_array_file_is_colour_as_it_is(files):
    from binpick.errors import FrameError

    rgb = load_frame(files / "depth.png", files / "intrinsics.json", "mm", files / "color.png").color
    np.save(files / "color.npy", rgb)
    frame = load_frame(files / "depth.png", files / "intrinsics.json", "mm", files / "color.npy")
    assert np.array_equal(frame.color, rgb)  # RGB as a camera driver holds it: no channel swap
    np.save(files / "color.npy", rgb[..., 0])
    with pytest.raises(FrameError, match=r"color.npy: a uint8 array of shape \(480, 640\), not \(H, W, 3\)"):
        load_frame(files / "depth.png", files / "intrinsics.json", "mm", files / "color.npy")


def test_a_depth_or_grey_image_given_as_colour_is_refused_and_rgba_is_colour(files):
    from binpick.errors import FrameError

    cv2.imwrite(str(files / "grey.png"), np.full((480, 640), 128, np.uint8))
    for name, words in (("depth.png", "a 16-bit image, not 8-bit colour"), ("grey.png", "a grey")):
        with pytest.raises(FrameError, match=f"{name}: {words}"):
            load_frame(files / "depth.png", files / "intrinsics.json", "mm", files / name)
    bgra = cv2.cvtColor(cv2.imread(str(files / "color.png")), cv2.COLOR_BGR2BGRA)
    cv2.imwrite(str(files / "color_rgba.png"), bgra)
    frame = load_frame(files / "depth.png", files / "intrinsics.json", "mm", files / "color_rgba.png")
    assert frame.color.shape == (480, 640, 3) and tuple(frame.color[0, 0]) == (255, 0, 0)


def test_a_one_channel_depth_array_is_depth(files):
    np.save(files / "depth_hw1.npy", np.load(files / "depth.npy")[..., None])  # (H, W, 1)
    frame = load_frame(files / "depth_hw1.npy", files / "intrinsics.json", "m")
    assert frame.depth.shape == (480, 640) and frame.warnings == ()


def test_colour_of_another_resolution_is_resized_and_said_so(files):
    big = cv2.resize(cv2.imread(str(files / "color.png")), (1280, 960), interpolation=cv2.INTER_NEAREST)
    cv2.imwrite(str(files / "color_big.png"), big)
    with pytest.warns(FrameWarning, match="1280x960"):
        frame = load_frame(files / "depth.png", files / "intrinsics.json", "mm", files / "color_big.png")
    assert frame.color.shape == (480, 640, 3) and tuple(frame.color[5, 5]) == (255, 0, 0)
    assert len(frame.warnings) == 1 and "resized" in frame.warnings[0]
    cv2.imwrite(str(files / "color_wide.png"), big[:600])  # another aspect ratio: not the same view
    with pytest.raises(ValueError, match="1280 columns|expected 480 rows"):
        load_frame(files / "depth.png", files / "intrinsics.json", "mm", files / "color_wide.png")


def test_wrong_unit_error_names_the_file(files):
    with pytest.raises(DepthUnitError, match="depth.npy"):
        load_frame(files / "depth.npy", files / "intrinsics.json", "mm")


def test_missing_file_is_named(files):
    with pytest.raises(FileNotFoundError, match="nothere.png"):  # a MissingFileError, a FrameError too
        load_frame(files / "nothere.png", files / "intrinsics.json", "mm")


def test_size_mismatch_between_depth_and_intrinsics(files):
    (files / "small.json").write_text(json.dumps(config.to_dict(Intrinsics(320, 240, 300, 300, 160, 120))))
    with pytest.raises(ValueError, match="320x240"):
        load_frame(files / "depth.png", files / "small.json", "mm")


def test_bad_intrinsics_and_pose_files(files):
    (files / "bad.json").write_text(json.dumps({"width": 640, "height": 480, "fx": 1.0}))
    with pytest.raises(ValueError, match="missing key"):
        read_intrinsics(files / "bad.json")
    (files / "bad_pose.json").write_text(json.dumps({"T_world_cam": np.diag([2, 1, 1, 1]).tolist()}))
    with pytest.raises(ValueError, match="bad_pose.json.*rotation"):
        read_pose(files / "bad_pose.json")
    (files / "short.txt").write_text("1 2 3")
    with pytest.raises(ValueError, match="expected 16 numbers"):
        read_pose(files / "short.txt")


def test_eight_bit_png_is_not_depth(files):
    cv2.imwrite(str(files / "gray.png"), np.zeros((480, 640), np.uint8))
    with pytest.raises(ValueError, match="8-bit"):
        load_frame(files / "gray.png", files / "intrinsics.json", "mm")


def test_config_fields_replaced_from_text_as_strictly_as_from_json():
    from binpick.lateral import LateralConfig

    got = config.replaced_from_text(
        LateralConfig(), {"slope_statistic": "median", "certainty": "0", "reject_planar_collisions": "true"}
    )
    assert (got.slope_statistic, got.certainty, got.reject_planar_collisions) == ("median", 0.0, True)
    assert got.grasp_depth == LateralConfig().grasp_depth  # the rest is kept
    with pytest.raises(ConfigError, match="unknown key"):
        config.replaced_from_text(LateralConfig(), {"no_such_field": "1"})
    with pytest.raises(ConfigError, match="expected a number"):
        config.replaced_from_text(LateralConfig(), {"certainty": "abc"})
    with pytest.raises(ConfigError, match="slope_statistic"):
        config.replaced(LateralConfig(), {"slope_statistic": "mode"})


def test_config_round_trip_and_strictness(tmp_path):
    bin = Bin((0.3, 0.2), 0.1, 0.01, Pose(0.5, 0.0, 0.02, 0.3).to_matrix())
    path = config.save(bin, tmp_path / "bin.json")
    again = config.load(Bin, path)
    assert again == bin
    np.testing.assert_allclose(again.T_world_bin, bin.T_world_bin)
    with pytest.raises(ConfigError, match="unknown key.*wall_hieght"):
        config.from_dict(Bin, {"wall_hieght": 0.1})
    with pytest.raises(ConfigError, match="expected 2 values"):
        config.from_dict(Bin, {"inner_size": [0.1, 0.2, 0.3]})
    with pytest.raises(ConfigError, match="implausible"):
        config.from_dict(Bin, {"inner_size": [280, 180]})
    with pytest.raises(ConfigError, match="missing required key 'fx'"):
        config.from_dict(Intrinsics, {"width": 1, "height": 1, "fy": 1, "cx": 0, "cy": 0})
    (tmp_path / "broken.json").write_text("{")
    with pytest.raises(ConfigError, match="broken.json: not valid JSON"):
        config.load(Bin, tmp_path / "broken.json")
