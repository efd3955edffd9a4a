"""Randomized training cells (binpick.sim.randomize) and the noise they add."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from binpick.camera import Camera
from binpick.cell.ranges import SENSORS, CellRanges, sensor_intrinsics
from binpick.gripper import ANY_GRIPPER_WIDTHS
from binpick.sim.camera import apply_depth_noise, clustered_holes
from binpick.sim.randomize import draw_cell
from binpick.sim.scene import DepthNoise, SimConfig, camera_pose


def _draws(count: int, ranges: CellRanges | None = None) -> list[SimConfig]:
    ranges = ranges or CellRanges(home_fraction=0.0)
    return [draw_cell(ranges, np.random.default_rng([7, i])) for i in range(count)]


def _bin_in_view(cell: SimConfig) -> bool:
    """Whether every corner of the bin's rim and floor projects into the cell's camera image."""
    bin = cell.placed_bin()
    hx, hy = bin.half_extents + bin.wall_thickness
    corners = [(sx * hx, sy * hy, z) for sx in (-1, 1) for sy in (-1, 1) for z in (0.0, bin.wall_height)]
    pixels, depth = Camera(cell.intrinsics, camera_pose(cell)).project(np.array(corners) + bin.T_world_bin[:3, 3])
    inside = (pixels >= 0) & (pixels <= [cell.intrinsics.width, cell.intrinsics.height])
    return bool(np.all(depth > 0) and np.all(inside))


def test_draws_are_reproducible_and_inside_their_ranges():
    ranges = CellRanges(home_fraction=0.0)
    assert _draws(5) == _draws(5)
    for cell in _draws(40):
        assert all(ranges.bin_side[0] <= side <= ranges.bin_side[1] for side in cell.bin.inner_size)
        assert cell.bin.wall_height == 0.0 or ranges.wall_height[0] <= cell.bin.wall_height <= ranges.wall_height[1]
        assert ranges.finger_length[0] <= cell.gripper.finger_length <= ranges.finger_length[1]
        assert ranges.max_stroke[0] <= cell.gripper.max_stroke <= ranges.max_stroke[1]
        assert cell.gripper.palm_half_length >= 0.5 * cell.gripper.max_stroke + cell.gripper.finger_thickness
        assert 0.0 <= cell.noise.hole_fraction <= ranges.hole_fraction[1]
        assert ranges.camera_tilt[0] <= cell.camera_tilt <= ranges.camera_tilt[1]
        # The filing bin never overlaps the pick bin.
        assert cell.filing_offset[1] > cell.bin.inner_size[1] + 2 * cell.bin.wall_thickness
    tables = sum(cell.bin.wall_height == 0 for cell in _draws(200))
    assert 10 <= tables <= 55  # table_fraction 0.15 of 200


def test_the_whole_bin_is_in_view_of_every_drawn_camera():
    for cell in _draws(60):
        assert _bin_in_view(cell)


def test_home_fraction_keeps_the_default_cell():
    assert all(cell == SimConfig() for cell in _draws(5, CellRanges(home_fraction=1.0)))
    homes = sum(cell == SimConfig() for cell in _draws(100, CellRanges()))
    assert 8 <= homes <= 35  # home_fraction 0.2 of 100


def test_sensor_intrinsics_match_their_field_of_view():
    for name, (width, height, fov) in SENSORS.items():
        intrinsics = sensor_intrinsics(name)
        assert (intrinsics.width, intrinsics.height) == (width, height)
        assert math.degrees(2 * math.atan(0.5 * width / intrinsics.fx)) == pytest.approx(fov)


def test_camera_yaw_turns_the_view_about_the_vertical():
    level = camera_pose(SimConfig())
    turned = camera_pose(SimConfig(camera_yaw=math.pi / 2))
    np.testing.assert_allclose(turned[:3, 3], level[:3, 3], atol=1e-12)  # straight down: same eye
    # Image up (-y of the camera) is world +y at yaw 0 and world -x at a quarter turn.
    np.testing.assert_allclose(-level[:3, 1], [0, 1, 0], atol=1e-12)
    np.testing.assert_allclose(-turned[:3, 1], [-1, 0, 0], atol=1e-12)
    tilted = camera_pose(SimConfig(camera_tilt=0.3, camera_yaw=math.pi / 2))
    assert tilted[0, 3] == pytest.approx(0.45 * math.sin(0.3))  # tilted from +x: the eye moved there


def test_clustered_holes_cover_their_fraction_in_few_blobs():
    rng = np.random.default_rng(0)
    for fraction in (0.05, 0.2, 0.35):
        holes = clustered_holes((480, 640), fraction, 24.0, rng)
        assert holes.mean() == pytest.approx(fraction, abs=0.005)
        blobs = cv2.connectedComponents(holes.astype(np.uint8))[0] - 1
        assert blobs < 0.01 * holes.sum()  # connected regions, not speckle


def test_flying_pixels_lie_between_the_two_sides_of_an_edge():
    depth = np.full((40, 40), 0.5, dtype=np.float32)
    depth[:, 20:] = 0.7
    noise = DepthNoise(sigma_0=0.0, sigma_2=0.0, baseline=0.0, edge_dropout=0.0, dropout=0.0, flying_pixels=1.0)
    out = apply_depth_noise(depth, 400.0, noise, np.random.default_rng(1))
    edge = out[:, 19:21]
    assert np.all((edge >= 0.5) & (edge <= 0.7)) and np.any((edge > 0.51) & (edge < 0.69))
    np.testing.assert_array_equal(out[:, :18], depth[:, :18])  # away from the edge: untouched


def test_model_widths_span_common_grippers():
    assert ANY_GRIPPER_WIDTHS[0] <= 0.02 and ANY_GRIPPER_WIDTHS[-1] >= 0.10
    assert list(ANY_GRIPPER_WIDTHS) == sorted(ANY_GRIPPER_WIDTHS)


@pytest.mark.slow
def test_a_drawn_cell_builds_renders_and_keeps_its_objects_in_the_bin():
    pytest.importorskip("mujoco")
    from binpick.sim.world import SimCell

    for cell_config in _draws(3):
        cell = SimCell(cell_config, "train", count=4, seed=11)
        frame = cell.observe()
        assert frame.depth.shape == cell_config.intrinsics.shape
        assert 0.4 < np.isfinite(frame.depth).mean() <= 1.0
        assert cell.remaining() + cell.state.lost == 4


def test_held_out_cells_see_their_bin_and_use_sensors_training_never_draws():
    from binpick.eval.cells import HELD_OUT_CELLS, held_out_cell

    trained = {(w, h) for w, h, _ in SENSORS.values()}
    for name in HELD_OUT_CELLS:
        cell = held_out_cell(name)
        assert (cell.intrinsics.width, cell.intrinsics.height) not in trained
        assert cell != SimConfig() and cell.gripper.openable(ANY_GRIPPER_WIDTHS)
        assert _bin_in_view(cell)


def test_the_held_out_scanned_set_loads_and_is_refused_for_training():
    from binpick.errors import ConfigError
    from binpick.sim.cell_source import SimCellSource
    from binpick.sim.objects import object_set

    ycb = object_set("ycb")
    assert len(ycb.fixed) == 16 and {"YcbBanana", "YcbHammer", "YcbMediumClamp"} <= {o.name for o in ycb.fixed}
    assert max(len(o.parts) for o in ycb.fixed) == 33  # the clamp's V-HACD parts, each kept
    with pytest.raises(ConfigError, match="held out"):
        SimCellSource(object_set="ycb")


def test_object_sets_joined_by_plus_draw_from_each_and_a_held_out_member_is_refused():
    from binpick.errors import ConfigError
    from binpick.sim.cell_source import SimCellSource
    from binpick.sim.objects import object_set

    joined = object_set("train+flat")
    drawn = joined.sample(np.random.default_rng(0), 200)
    families = {o.family for o in drawn}
    assert "flat" in families and len(families - {"flat"}) >= 5
    assert 0.3 < sum(o.family == "flat" for o in drawn) / 200 < 0.7  # half from each (flat is also a train family)
    with pytest.raises(ConfigError, match="held out"):
        SimCellSource(object_set="train+ycb")


@pytest.mark.slow  # three simulated cells built: the slow tier
def test_a_share_of_tilted_tables_is_planned_on_the_plane_facing_the_camera(tmp_path):
    """``facing_camera_fraction``: a table under a tilted camera is planned as the camera-tilt row
    plans it (a slope in the image), the cells drawn are the same with and without it, and the
    collector plans on that plane."""
    from binpick.cell.ranges import CellRanges
    from binpick.learn.collector import Collector
    from binpick.learn.config import LearnConfig
    from binpick.sim.cell_source import SimCellSource

    tables = dict(table_fraction=1.0, home_fraction=0.0, camera_tilt=(0.3, 0.4), bin_side=(0.2, 0.3))
    ranges = CellRanges(**tables, facing_camera_fraction=1.0)
    facing = SimCellSource(ranges=ranges, run_seed=3)
    own = SimCellSource(ranges=CellRanges(**tables), run_seed=3)
    cell, same = facing(0, 11), own(0, 11)
    try:
        assert cell.config == same.config and same.planning_bin is None
        camera_axis = cell.camera.camera.T_world_cam[:3, 2]
        assert np.dot(cell.planning_bin.T_world_bin[:3, 2], camera_axis) == pytest.approx(-1.0)
        assert np.dot(cell.bin.T_world_bin[:3, 2], camera_axis) > -0.96  # the table itself is tilted 0.3-0.4 rad
    finally:
        same.close()
    collector = Collector(LearnConfig(attempts=10, cells=ranges), tmp_path, facing)
    collector._new_scene(0, 0)  # episode 0's cell again, as the loop asks for it (the last one is closed)
    try:
        assert collector.cell.planning_bin is not None
        assert collector._current_planner().bin is collector.cell.planning_bin
    finally:
        collector.cell.close()
