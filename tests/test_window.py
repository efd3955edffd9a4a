import math

import numpy as np
import pytest

from binpick.ortho import OrthoSpec
from binpick.window import PlanarGrid, crop_window, default_angles, rotate_stack

SPEC = OrthoSpec((0.32, 0.22), 320.0)


def _blob(spec: OrthoSpec, x0: float, y0: float, sigma: float = 0.004) -> np.ndarray:
    """(rows, cols) float32 Gaussian bump centred on plane point (x0, y0)."""
    rows, cols = spec.shape
    x, y = spec.pixel_to_plane(*np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij"))
    return np.exp(-((x - x0) ** 2 + (y - y0) ** 2) / (2 * sigma**2)).astype(np.float32)


def _centroid(window: np.ndarray) -> tuple[float, float]:
    rows, cols = np.indices(window.shape)
    total = window.sum()
    return float((rows * window).sum() / total), float((cols * window).sum() / total)


@pytest.mark.parametrize("size", [32, 33])
@pytest.mark.parametrize("a", np.linspace(-math.pi, math.pi, 13))
def test_marker_lands_at_window_centre_for_every_angle(size, a):
    x0, y0 = 0.037, -0.021
    window = crop_window(_blob(SPEC, x0, y0), SPEC, x0, y0, a, size, fill=0.0)
    row, col = _centroid(window)
    centre = (size - 1) / 2.0
    assert abs(row - centre) < 0.05 and abs(col - centre) < 0.05


@pytest.mark.parametrize("a", [0.0, 0.4, -1.2, 2.5])
def test_window_axes_are_the_grasp_axes(a):
    # A marker 1 cm along the jaw axis x_grasp appears 3.2 px right of the centre; one 1 cm along
    # y_grasp appears 3.2 px above it.
    x0, y0, d = 0.01, 0.02, 0.01
    size = 33
    centre = (size - 1) / 2.0
    jaw = crop_window(_blob(SPEC, x0 + d * math.cos(a), y0 + d * math.sin(a)), SPEC, x0, y0, a, size, fill=0.0)
    row, col = _centroid(jaw)
    assert abs(row - centre) < 0.05 and abs(col - (centre + d * SPEC.pixels_per_metre)) < 0.05
    side = crop_window(_blob(SPEC, x0 - d * math.sin(a), y0 + d * math.cos(a)), SPEC, x0, y0, a, size, fill=0.0)
    row, col = _centroid(side)
    assert abs(row - (centre - d * SPEC.pixels_per_metre)) < 0.05 and abs(col - centre) < 0.05


def test_window_outside_image_is_unknown_and_channels_are_kept():
    image = np.ones(SPEC.shape + (4,), dtype=np.float32)
    window = crop_window(image, SPEC, 0.16, 0.0, 0.0, 32)
    assert window.shape == (32, 32, 4)
    assert np.isnan(window[:, -1]).all() and np.isfinite(window[:, 0]).all()
    six = crop_window(np.ones(SPEC.shape + (6,), dtype=np.float32), SPEC, 0.0, 0.0, 0.3, 16)
    assert six.shape == (16, 16, 6) and np.allclose(six, 1.0)


def test_nan_stays_unknown_under_bilinear_sampling():
    image = np.zeros(SPEC.shape, dtype=np.float32)
    row, col = (int(v) for v in SPEC.plane_to_pixel(0.0, 0.0))
    image[row, col] = np.nan
    window = crop_window(image, SPEC, 0.0, 0.0, 0.3, 9)
    assert np.isnan(window).any() and np.isfinite(window).sum() > 60


def test_default_angles_like_the_authors():
    angles = default_angles(20)
    assert len(angles) == 20
    assert math.isclose(angles[0], -(math.pi / 2 - 0.1)) and math.isclose(angles[-1], math.pi / 2 - 0.1)
    assert 0.0 not in angles


@pytest.mark.parametrize("stride", [1, 2, 3])
@pytest.mark.parametrize("window", [31, 32])
def test_index_pose_index_round_trip(stride, window):
    grid = PlanarGrid(default_angles(20), 110, window, 320.0, stride, centre=(0.01, -0.005))
    k, i, j = (axis.ravel() for axis in np.indices(grid.shape))
    x, y, a = grid.pose(k, i, j)
    k2, i2, j2, inside = grid.index(x, y, a)
    assert inside.all()
    np.testing.assert_array_equal(k2, k)
    np.testing.assert_array_equal(i2, i)
    np.testing.assert_array_equal(j2, j)
    # The jaw symmetry: a + pi is the same grasp.
    k3, i3, j3, _ = grid.index(x, y, a + math.pi)
    np.testing.assert_array_equal(k3, k)


@pytest.mark.parametrize("stride", [1, 2, 4])
def test_pose_to_nearest_cell_is_within_half_a_cell(stride):
    grid = PlanarGrid((0.3,), 110, 32, 320.0, stride)
    rng = np.random.default_rng(stride)
    x, y = rng.uniform(-0.08, 0.08, (2, 500))
    k, i, j, inside = grid.index(x, y, np.full(500, 0.3))
    assert inside.all()
    gx, gy, _ = grid.pose(k, i, j)
    # Offsets in the grasp frame, in output cells: at most half a cell along each grasp axis.
    ca, sa = math.cos(0.3), math.sin(0.3)
    along = (ca * (x - gx) + sa * (y - gy)) * grid.pixels_per_metre / stride
    across = (-sa * (x - gx) + ca * (y - gy)) * grid.pixels_per_metre / stride
    assert np.abs(along).max() <= 0.5 + 1e-9 and np.abs(across).max() <= 0.5 + 1e-9


def test_output_shape_for_the_paper_sizes():
    assert PlanarGrid(default_angles(20), 110, 32, 320.0).shape == (20, 79, 79)
    assert PlanarGrid(default_angles(20), 110, 32, 320.0, stride=2).shape == (20, 40, 40)


@pytest.mark.parametrize("stride", [1, 2])
def test_network_window_in_rotated_stack_equals_cropped_window_of_its_pose(stride):
    # What the network sees at output cell (k, i, j) must be exactly the window of grid.pose(k, i, j).
    rng = np.random.default_rng(0)
    smooth = sum(_blob(SPEC, *rng.uniform(-0.12, 0.12, 2), sigma=0.01) for _ in range(8)).astype(np.float32)
    grid = PlanarGrid(default_angles(6), 96, 32, SPEC.pixels_per_metre, stride, centre=(0.005, 0.0))
    stack = rotate_stack(smooth, SPEC, grid, fill=0.0)
    assert stack.shape == (6, 96, 96)
    for k, i, j in [(0, 0, 0), (2, 10, 20), (5, grid.output_size - 1, 3), (3, 17, grid.output_size - 1)]:
        x, y, a = grid.pose(k, i, j)
        expected = crop_window(smooth, SPEC, float(x), float(y), float(a), 32, fill=0.0)
        seen = stack[k, i * stride : i * stride + 32, j * stride : j * stride + 32]
        np.testing.assert_allclose(seen, expected, atol=2e-3)


@pytest.mark.parametrize("channels", [1, 4, 6])
def test_rotated_stack_of_a_multichannel_image_is_its_channel_groups_rotated(channels):
    # 4 channels go through cv2 in place; 1 and more than 4 take other paths (cv2 resamples at
    # most 4 channels at once, so 6 are rotated as 4 + 2; cv2's 2-channel path rounds differently
    # from its 1-channel one, hence groups, not single channels).
    rng = np.random.default_rng(1)
    image = rng.random(SPEC.shape + (channels,), dtype=np.float32)
    grid = PlanarGrid(default_angles(3), 64, 32, SPEC.pixels_per_metre, 2)
    stack = rotate_stack(image, SPEC, grid, fill=0.0)
    assert stack.shape == (3, 64, 64, channels) and stack.dtype == np.float32
    for first in range(0, channels, 4):
        group = np.ascontiguousarray(image[..., first : first + 4])
        expected = rotate_stack(group if group.shape[2] > 1 else group[..., 0], SPEC, grid, fill=0.0)
        got = stack[..., first : first + 4]
        np.testing.assert_array_equal(got, expected.reshape(got.shape))


def test_stack_resolution_must_match_the_grid():
    grid = PlanarGrid((0.0,), 64, 32, 300.0)
    with pytest.raises(ValueError, match="px/m"):
        rotate_stack(np.zeros(SPEC.shape, np.float32), SPEC, grid)


@pytest.mark.parametrize(
    "kwargs, message",
    [(dict(angles=()), "at least one angle"), (dict(window_size=200), "window_size"), (dict(stride=0), "stride")],
)
def test_bad_grids_are_refused(kwargs, message):
    base = dict(angles=(0.0,), image_size=110, window_size=32, pixels_per_metre=320.0)
    with pytest.raises(ValueError, match=message):
        PlanarGrid(**{**base, **kwargs})


def test_wrong_image_shape_is_refused():
    with pytest.raises(ValueError, match="rows, cols"):
        crop_window(np.zeros((5, 5), np.float32), SPEC, 0.0, 0.0, 0.0, 32)
