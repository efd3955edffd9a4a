import math

import numpy as np
import pytest

from binpick import jit
from binpick.camera import Camera, D435_640x480, look_at
from binpick.geometry import Pose, invert_transform, make_transform, rot_x
from binpick.ortho import OrthoSpec, plane_pose_from_points, render, render_depth, render_points, zbuffer_reference
from binpick.synthetic import Box, SyntheticScene
from binpick.workspace import Bin


def _grid_points(x_range, y_range, z, step=0.0005):
    x, y = np.meshgrid(np.arange(*x_range, step), np.arange(*y_range, step), indexing="ij")
    return np.stack([x.ravel(), y.ravel(), np.full(x.size, z)], axis=1)


def test_flat_plane_gives_a_constant_fully_known_image():
    spec = OrthoSpec((0.1, 0.06), 200.0)
    image = render_points(_grid_points((-0.06, 0.06), (-0.04, 0.04), 0.05), spec)
    assert image.known.all()
    np.testing.assert_allclose(image.height, 0.05, atol=1e-7)


def test_zbuffer_keeps_the_top_of_two_overlapping_surfaces_and_its_colour():
    spec = OrthoSpec((0.1, 0.1), 100.0)
    low = _grid_points((-0.05, 0.05), (-0.05, 0.05), 0.01, step=0.002)
    high = _grid_points((-0.02, 0.02), (-0.02, 0.02), 0.04, step=0.002)
    # The high surface first, so that "last writer wins" would be caught, then the low one.
    points = np.vstack([high, low])
    colors = np.vstack([np.tile([255, 0, 0], (len(high), 1)), np.tile([0, 0, 255], (len(low), 1))]).astype(np.uint8)
    image = render_points(points, spec, colors)
    row, col = (int(round(v)) for v in spec.plane_to_pixel(0.0, 0.0))
    assert math.isclose(image.height[row, col], 0.04, rel_tol=1e-6)
    assert tuple(image.color[row, col]) == (255, 0, 0)
    row, col = (int(round(v)) for v in spec.plane_to_pixel(0.04, 0.04))
    assert math.isclose(image.height[row, col], 0.01, rel_tol=1e-6)
    assert tuple(image.color[row, col]) == (0, 0, 255)


def test_points_outside_rectangle_or_height_range_are_dropped_and_cells_stay_unknown():
    spec = OrthoSpec((0.1, 0.1), 100.0, height_range=(0.0, 0.1))
    points = np.array(
        [
            [0.003, 0.004, 0.05],  # kept (inside cell row 4, col 5)
            [0.2, 0.0, 0.05],  # outside in x
            [0.0, -0.051, 0.05],  # outside in y (just past the edge)
            [0.02, 0.02, 0.5],  # above the range
            [0.03, 0.03, -0.01],  # below the range
            [np.nan, 0.0, 0.0],  # invalid
        ]
    )
    image = render_points(points, spec)
    assert image.known.sum() == 1
    assert image.known[4, 5]
    row, col = (int(round(v)) for v in spec.plane_to_pixel(0.003, 0.004))
    assert (row, col) == (4, 5)


def test_pixel_plane_mapping_is_exact_at_cell_centres_and_edges():
    spec = OrthoSpec((0.1, 0.05), 100.0)  # 10 x 5 cells of 1 cm
    assert spec.shape == (5, 10)
    x, y = spec.pixel_to_plane(0, 0)
    assert math.isclose(x, -0.045) and math.isclose(y, 0.02)
    # A point just inside a cell's lower-left edge lands in that cell.
    image = render_points(np.array([[-0.05 + 1e-9, -0.025 + 1e-9, 0.0]]), spec)
    assert image.known[4, 0]


@pytest.mark.parametrize("seed", range(3))
def test_compiled_kernel_matches_numpy_reference_on_random_clouds(seed):
    rng = np.random.default_rng(seed)
    spec = OrthoSpec((0.3, 0.2), 250.0, (0.0, 0.2), Pose(0.05, -0.02, 0.01, 0.3, 0.1, -0.05).to_matrix())
    points = rng.uniform([-0.2, -0.15, -0.05], [0.25, 0.15, 0.25], (50_000, 3))
    image = render_points(points, spec)
    height, winner = zbuffer_reference(points, spec)
    np.testing.assert_array_equal(np.isnan(image.height), np.isnan(height))
    np.testing.assert_allclose(image.height, height, equal_nan=True, atol=1e-6)
    colors = rng.integers(0, 256, (len(points), 3), dtype=np.uint8)
    colored = render_points(points, spec, colors)
    known = winner >= 0
    np.testing.assert_array_equal(colored.color[known], colors[winner[known]])


@pytest.mark.skipif(not jit.available(), reason="numba is not installed: only the NumPy versions run")
def test_numpy_versions_of_the_kernels_equal_the_compiled_ones_to_the_bit():
    """What runs where numba does not (binpick.jit): every cell's height and winning pixel the same,
    on a tilted view with invalid pixels and on a float32 cloud with exact ties."""
    scene = SyntheticScene.random(np.random.default_rng(3), 10)
    camera = Camera(D435_640x480, look_at((0.0, -0.25, 0.45), (0.0, 0.0, 0.0)))
    depth = scene.render(camera).depth
    depth[::7, ::5] = np.nan
    depth[1::9, ::3] = 0.0
    spec = OrthoSpec.for_bin(scene.bin, 320.0)
    intr, low_high = camera.intrinsics, spec.height_range
    projection = render._projection(invert_transform(spec.T_world_plane) @ camera.T_world_cam, spec)
    depth_args = (depth, intr.fx, intr.fy, intr.cx, intr.cy, projection, *spec.shape, *low_high)
    points = np.random.default_rng(1).uniform([-0.2, -0.15, -0.05], [0.25, 0.15, 0.25], (20_000, 3))
    points = np.concatenate([points, points[:5000]]).astype(np.float32)  # exact ties: the first wins
    points_args = (points, render._projection(invert_transform(spec.T_world_plane), spec), *spec.shape, *low_high)
    for compiled, numpy_version, args in (
        (render._zbuffer_depth.dispatcher(), render._zbuffer_depth_numpy, depth_args),
        (render._zbuffer_points.dispatcher(), render._zbuffer_points_numpy, points_args),
    ):
        outputs = []
        for run in (compiled, numpy_version):
            best, winner = render._buffers(spec)
            run(*args, best, winner)
            outputs.append((best, winner))
        np.testing.assert_array_equal(outputs[0][0], outputs[1][0])
        np.testing.assert_array_equal(outputs[0][1], outputs[1][1])
        assert (outputs[0][1] >= 0).sum() > 1000


def test_depth_path_matches_points_path_for_a_tilted_camera():
    scene = SyntheticScene.random(np.random.default_rng(3), 10)
    camera = Camera(D435_640x480, look_at((0.0, -0.25, 0.45), (0.0, 0.0, 0.0)))
    frame = scene.render(camera)
    spec = OrthoSpec.for_bin(scene.bin, 320.0)
    # float64 back-projection, so that both paths see the same numbers up to rounding.
    valid = np.isfinite(frame.depth)
    rays = camera.intrinsics.rays().astype(np.float64)[valid]
    points = (rays * frame.depth[valid].astype(np.float64)[:, None]) @ camera.T_world_cam[
        :3, :3
    ].T + camera.T_world_cam[:3, 3]
    from_depth = render_depth(frame.depth, camera, spec)
    height, _ = zbuffer_reference(points, spec)
    disagree = np.isnan(from_depth.height) != np.isnan(height)
    assert disagree.sum() <= 2  # rounding at a cell border may move a single point
    both = ~np.isnan(height) & ~np.isnan(from_depth.height)
    assert np.mean(np.abs(from_depth.height[both] - height[both]) < 1e-6) > 0.999


def test_top_down_render_of_synthetic_box_has_its_exact_height():
    box = Box((0.03, -0.02, 0.02), (0.02, 0.015, 0.02), yaw=0.3)
    scene = SyntheticScene(Bin(), (box,))
    camera = Camera(D435_640x480, look_at((0.0, 0.0, 0.45), (0.0, 0.0, 0.0)))
    spec = OrthoSpec.for_bin(scene.bin, 320.0)
    image = render_depth(scene.render(camera).depth, camera, spec)
    row, col = (int(round(v)) for v in spec.plane_to_pixel(0.03, -0.02))
    assert math.isclose(image.height[row, col], 0.04, abs_tol=1e-5)
    row, col = (int(round(v)) for v in spec.plane_to_pixel(-0.1, 0.05))
    assert math.isclose(image.height[row, col], 0.0, abs_tol=1e-5)  # bare floor


def test_oblique_plane_heights_are_measured_along_the_plane_normal():
    # A floor tilted by 0.3 rad about world x, imaged in its own plane frame: heights are ~0.
    tilt = make_transform(rot_x(0.3), [0.0, 0.0, 0.1])
    spec = OrthoSpec((0.1, 0.1), 100.0, (-0.01, 0.1), tilt)
    floor_in_plane = _grid_points((-0.06, 0.06), (-0.06, 0.06), 0.0, step=0.002)
    floor_world = floor_in_plane @ tilt[:3, :3].T + tilt[:3, 3]
    image = render_points(floor_world, spec)
    assert image.known.all()
    np.testing.assert_allclose(image.height, 0.0, atol=1e-9)


def test_plane_pose_from_points_keeps_the_x_hint():
    T = plane_pose_from_points([0, 0, 1], [0, 0, 2], x_hint_world=[1, 1, 0])
    np.testing.assert_allclose(T[:3, 2], [0, 0, 1])
    np.testing.assert_allclose(T[:3, 0], [math.sqrt(0.5), math.sqrt(0.5), 0])
    np.testing.assert_allclose(invert_transform(T) @ T, np.eye(4), atol=1e-12)


def test_bin_mask_paints_the_outside():
    bin = Bin((0.2, 0.1), 0.08)
    spec = OrthoSpec.for_bin(bin, 100.0, margin=0.02)
    image = render_points(_grid_points((-0.15, 0.15), (-0.1, 0.1), 0.0, step=0.002), spec)
    inside = spec.bin_interior(bin)
    assert inside.sum() == 20 * 10  # the 20 x 10 cells of the inner floor
    painted = image.masked(inside, fill_height=bin.wall_height)
    np.testing.assert_allclose(painted.height[~inside], 0.08)
    np.testing.assert_allclose(painted.height[inside], 0.0)
    unknown = image.masked(inside)
    assert np.isnan(unknown.height[~inside]).all()


@pytest.mark.parametrize(
    "points, message",
    [(np.zeros((0, 3)), "empty"), (np.zeros((5, 2)), r"\(N, 3\)"), (np.zeros(3), r"\(N, 3\)")],
)
def test_bad_point_clouds_give_clear_errors(points, message):
    with pytest.raises(ValueError, match=message):
        render_points(points, OrthoSpec())


def test_all_nan_depth_is_an_error_but_a_view_of_nothing_in_range_is_not():
    camera = Camera(D435_640x480, look_at((0, 0, 0.45), (0, 0, 0)))
    with pytest.raises(ValueError, match="no valid pixel"):
        render_depth(np.full((480, 640), np.nan, dtype=np.float32), camera, OrthoSpec())
    far = render_depth(np.full((480, 640), 3.0, dtype=np.float32), camera, OrthoSpec())
    assert not far.known.any()


def test_colour_shape_is_checked():
    camera = Camera(D435_640x480)
    with pytest.raises(ValueError, match="color"):
        render_depth(np.ones((480, 640), np.float32), camera, OrthoSpec(), color=np.zeros((480, 640), np.uint8))


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(size=(0.0, 0.1)), "positive"),
        (dict(pixels_per_metre=0), "positive"),
        (dict(height_range=(0.1, 0.0)), "min < max"),
        (dict(size=(300.0, 200.0)), "implausibly large"),
    ],
)
def test_bad_specs_are_refused(kwargs, message):
    with pytest.raises(ValueError, match=message):
        OrthoSpec(**kwargs)
