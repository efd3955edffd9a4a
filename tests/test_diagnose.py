"""Hints for a frame that shows nothing of the bin: each mistake a user makes gets its own line."""

import numpy as np
import pytest

from binpick.camera import Camera, D435_640x480, look_at
from binpick.frame import RGBDFrame
from binpick.geometry import make_transform
from binpick.synthetic import SyntheticScene
from binpick.workspace.diagnose import view_hint


@pytest.fixture(scope="module")
def frame():
    scene = SyntheticScene.random(np.random.default_rng(2), 6)
    return scene.render(Camera(D435_640x480, look_at((0.0, -0.1, 0.5), (0.0, 0.0, 0.0)))), scene.bin


def test_a_good_frame_needs_no_hint(frame):
    assert view_hint(*frame) is None


@pytest.mark.parametrize("factor", [10.0, 0.1, 1000.0])
def test_a_unit_off_by_a_power_of_ten_is_named_with_the_factor(frame, factor):
    seen, bin = frame
    hint = view_hint(RGBDFrame(seen.depth * factor, seen.camera, seen.color), bin)
    assert hint is not None and f"about {factor:g} times" in hint and "unit" in hint


def test_a_missing_pose_says_so(frame):
    seen, bin = frame
    hint = view_hint(RGBDFrame(seen.depth, Camera(seen.camera.intrinsics), seen.color), bin)
    assert hint is not None and "no camera pose" in hint


def test_a_bin_beside_the_view_and_a_camera_too_high_are_told_apart(frame):
    seen, bin = frame
    beside = bin.__class__(bin.inner_size, bin.wall_height, bin.wall_thickness, make_transform(np.eye(3), (2.0, 0, 0)))
    assert "over the bin's floor" in view_hint(seen, beside)
    raised = seen.camera.T_world_cam.copy()
    raised[2, 3] += 0.6  # the pose says 0.6 m higher than the camera is: the floor comes out 0.6 m up
    hint = view_hint(RGBDFrame(seen.depth, Camera(seen.camera.intrinsics, raised), seen.color), bin)
    assert hint is not None and "above it" in hint


def test_a_bin_far_away_or_a_pose_in_millimetres_is_not_blamed_on_the_depth_unit(frame):
    seen, bin = frame
    far = bin.__class__(bin.inner_size, bin.wall_height, bin.wall_thickness, make_transform(np.eye(3), (5.0, 0, 0)))
    millimetres = seen.camera.T_world_cam.copy()
    millimetres[:3, 3] *= 1000.0
    for hint in (
        view_hint(seen, far),
        view_hint(RGBDFrame(seen.depth, Camera(seen.camera.intrinsics, millimetres), seen.color), bin),
    ):
        assert hint is not None and "unit" not in hint and "T_world_bin and the camera pose" in hint
