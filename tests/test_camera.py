import math

import numpy as np
import pytest

from binpick.camera import Camera, D435_640x480, DepthUnitError, Intrinsics, depth_scale, depth_to_metres, look_at


def test_named_and_numeric_depth_units():
    assert depth_scale("m") == 1.0
    assert depth_scale("mm") == 1e-3
    assert depth_scale("0.1mm") == 1e-4
    assert depth_scale("0.00025") == 0.00025
    assert depth_scale(0.001) == 0.001
    with pytest.raises(DepthUnitError, match="unknown depth unit"):
        depth_scale("furlongs")
    with pytest.raises(DepthUnitError, match="positive"):
        depth_scale(-1)


def test_millimetre_png_converts_and_marks_zero_invalid():
    raw = np.array([[0, 500], [1000, 65535]], dtype=np.uint16)
    metres = depth_to_metres(raw, "mm")
    assert metres.dtype == np.float32
    assert np.isnan(metres[0, 0])
    np.testing.assert_allclose(metres[0, 1], 0.5)
    np.testing.assert_allclose(metres[1, 0], 1.0)


def test_float_metres_with_nan_and_inf_as_missing():
    depth = np.array([[0.5, np.nan], [np.inf, -1.0]], dtype=np.float32)
    metres = depth_to_metres(depth, "m")
    assert np.isfinite(metres).sum() == 1


def test_integer_image_read_as_metres_is_refused():
    with pytest.raises(DepthUnitError, match="integer depth"):
        depth_to_metres(np.full((4, 4), 600, dtype=np.uint16), "m")


def test_millimetres_read_as_metres_is_refused_and_the_fit_is_suggested():
    depth = np.full((4, 4), 600.0, dtype=np.float32)  # 600 "m": really 600 mm
    with pytest.raises(DepthUnitError, match=r"mm"):
        depth_to_metres(depth, "m")


def test_metres_read_as_millimetres_is_refused():
    with pytest.raises(DepthUnitError, match="outside the plausible"):
        depth_to_metres(np.full((4, 4), 0.6, dtype=np.float32), "mm")


def test_unit_check_on_sparse_depth_uses_every_valid_pixel():
    """The plausibility median samples every 4th row and column; a sparse image whose valid pixels
    all lie between the samples is still checked on what it has."""
    depth = np.full((480, 640), np.nan, np.float32)
    depth[1::4, 1::8] = 0.8  # 9,600 valid pixels, none on the sampled grid
    assert np.nanmax(depth_to_metres(depth, "m")) == pytest.approx(0.8)
    with pytest.raises(DepthUnitError, match="median valid depth is 0.0008 m"):
        depth_to_metres(depth, "mm")


@pytest.mark.parametrize("depth", [np.full((3, 3), np.nan), np.zeros((3, 3), dtype=np.uint16)])
def test_depth_without_any_valid_pixel_is_an_error(depth):
    with pytest.raises(ValueError, match="no valid pixel"):
        depth_to_metres(depth, "mm" if depth.dtype == np.uint16 else "m")


def test_depth_must_be_two_dimensional():
    with pytest.raises(ValueError, match="2-D"):
        depth_to_metres(np.ones((2, 2, 2)), "m")


def test_intrinsics_validation_and_matrix():
    intr = Intrinsics.from_matrix([[600, 0, 320], [0, 610, 240], [0, 0, 1]], 640, 480)
    assert (intr.fx, intr.fy, intr.cx, intr.cy) == (600, 610, 320, 240)
    np.testing.assert_allclose(intr.K, [[600, 0, 320], [0, 610, 240], [0, 0, 1]])
    with pytest.raises(ValueError, match="positive"):
        Intrinsics(640, 480, -1, 600, 320, 240)
    with pytest.raises(ValueError, match="skew|fx,0,cx"):
        Intrinsics.from_matrix([[600, 2, 320], [0, 610, 240], [0, 0, 1]], 640, 480)


def test_back_projection_of_known_pixels():
    intr = Intrinsics(4, 3, 2.0, 2.0, 1.5, 1.0)
    depth = np.full((3, 4), np.nan, dtype=np.float32)
    depth[1, 3] = 2.0  # u = 3, v = 1: x = (3 - 1.5) / 2 * 2 = 1.5, y = 0
    depth[0, 0] = 1.0  # u = 0, v = 0: x = -0.75, y = -0.5
    points, index = Camera(intr).depth_to_points(depth, frame="cam")
    np.testing.assert_allclose(points, [[-0.75, -0.5, 1.0], [1.5, 0.0, 2.0]])
    np.testing.assert_array_equal(index, [0, 7])


def test_projection_inverts_back_projection_in_the_world_frame():
    camera = Camera(D435_640x480, look_at((0.1, -0.2, 0.6), (0.0, 0.0, 0.0)))
    depth = np.random.default_rng(1).uniform(0.4, 0.8, (480, 640)).astype(np.float32)
    points, index = camera.depth_to_points(depth)
    uv, z = camera.project(points)
    np.testing.assert_allclose(uv[:, 0], index % 640, atol=2e-3)
    np.testing.assert_allclose(uv[:, 1], index // 640, atol=2e-3)
    np.testing.assert_allclose(z, depth.reshape(-1), rtol=1e-5)


def test_top_down_look_at_keeps_world_x_right_and_y_up():
    T = look_at((0, 0, 1), (0, 0, 0))
    np.testing.assert_allclose(T[:3, :3], [[1, 0, 0], [0, -1, 0], [0, 0, -1]], atol=1e-12)
    tilted = look_at((0, -math.sin(0.4), math.cos(0.4)), (0, 0, 0))
    assert math.isclose(math.acos(-tilted[2, 2]), 0.4, rel_tol=1e-9)


def test_image_shape_mismatch_names_both_sizes():
    with pytest.raises(ValueError, match="640x480"):
        Camera(D435_640x480).depth_to_points(np.ones((10, 10), dtype=np.float32))
