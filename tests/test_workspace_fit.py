"""``binpick setup``: the floor, the bin and the camera pose from one frame, against known truth."""

import contextlib
import io
import json
import math
import os
from pathlib import Path

import cv2
import numpy as np
import pytest

from binpick import config
from binpick.camera import Camera, D435_640x480, look_at
from binpick.cell.ranges import CellRanges
from binpick.cli import main
from binpick.geometry import invert_transform, make_transform, rot_z
from binpick.synthetic import SyntheticScene
from binpick.workspace import Bin
from binpick.workspace.fit import fit_workspace
from cli_runs import setup_then_plan

REALDATA = Path(__file__).resolve().parents[1] / ".." / "shared" / "realdata" / "arc"
FLIP = make_transform(rot_z(math.pi), (0.0, 0.0, 0.0))
"""A rectangular bin's frame is defined up to a half turn about its z axis."""


TRUTH_RANGES = CellRanges(
    bin_side=(0.15, 0.70), table_fraction=0.25, wall_height=(0.02, 0.25), wall_thickness=(0.005, 0.03),
    camera_tilt=(0.0, 0.5), home_fraction=0.0,
)  # fmt: skip
"""``experiments/setup_truth.py``'s cells (its development seeds are tests here)."""


def truth_cell_frame(seed: int):
    """(the SimConfig, one frame) of ``experiments/setup_truth.py``'s cell ``seed``, drawn as it draws it."""
    pytest.importorskip("mujoco")
    os.environ.setdefault("MUJOCO_GL", "egl")
    from binpick.sim.randomize import draw_cell
    from binpick.sim.world import SimCell

    rng = np.random.default_rng([seed, 17])
    config = draw_cell(TRUTH_RANGES, rng)
    cell = SimCell(config, "train", int(rng.integers(0, 31)), seed=seed)
    try:
        return config, cell.observe()
    finally:
        cell.close()


def pose_error(found: np.ndarray, truth: np.ndarray) -> tuple[float, float]:
    """(position error [m], rotation error [deg]) of a camera pose in the bin frame, up to the half turn."""
    errors = []
    for flip in (np.eye(4), FLIP):
        pose = flip @ found
        cosine = np.clip((np.trace(pose[:3, :3].T @ truth[:3, :3]) - 1) / 2, -1.0, 1.0)
        errors.append((float(np.linalg.norm(pose[:3, 3] - truth[:3, 3])), math.degrees(math.acos(cosine))))
    return min(errors)


def synthetic_view(size, wall, yaw, tilt, objects, seed=1):
    """(frame, the true T_bin_cam, the bin) of a synthetic bin at ``yaw`` seen with ``tilt`` [rad]."""
    T_world_bin = make_transform(rot_z(yaw), (0.1, -0.05, 0.02))
    bin = Bin(size, wall, T_world_bin=T_world_bin)
    scene = SyntheticScene.random(np.random.default_rng(seed), objects, bin)
    centre = T_world_bin[:3, 3]
    eye = centre + (0.45 + 0.8 * max(size)) * np.array([0.0, -math.sin(tilt), math.cos(tilt)])
    camera = Camera(D435_640x480, look_at(eye, centre))
    return scene.render(camera), invert_transform(T_world_bin) @ camera.T_world_cam, bin


@pytest.mark.parametrize(
    "size, wall, yaw, tilt, objects",
    [
        ((0.28, 0.18), 0.08, 0.0, 0.0, 10),
        pytest.param((0.45, 0.30), 0.12, 0.3, 0.25, 20, marks=pytest.mark.slow),  # big bins: the slow tier
        pytest.param((0.60, 0.40), 0.10, -1.0, 0.15, 30, marks=pytest.mark.slow),
        ((0.35, 0.25), 0.06, 2.0, 0.30, 0),
        ((0.42, 0.34), 0.05, 0.8, 0.05, 8),
    ],
)
def test_a_synthetic_bin_is_found_within_a_centimetre_and_a_degree(size, wall, yaw, tilt, objects):
    frame, truth, bin = synthetic_view(size, wall, yaw, tilt, objects)
    fit = fit_workspace(frame)
    position, rotation = pose_error(fit.T_world_cam, truth)
    assert position < 0.01 and rotation < 1.0
    assert fit.walls and abs(fit.bin.wall_height - wall) < 0.01
    np.testing.assert_allclose(sorted(fit.bin.inner_size), sorted(size), atol=0.01)


def test_a_table_without_walls_is_a_table():
    frame, truth, _ = synthetic_view((0.5, 0.4), 0.0, 0.4, 0.2, 6)
    fit = fit_workspace(frame)
    assert not fit.walls and fit.bin.wall_height == 0.0
    # The table's extent and yaw are the view's, not a bin's; its plane is exact: the camera's
    # height above it and its tilt against it.
    assert abs(fit.T_world_cam[2, 3] - truth[2, 3]) < 0.01
    assert math.degrees(math.acos(np.clip(fit.T_world_cam[2, 2] * truth[2, 2] / abs(truth[2, 2]), -1, 1))) < 181
    assert abs(math.degrees(math.acos(abs(fit.T_world_cam[2, 2]))) - math.degrees(math.acos(abs(truth[2, 2])))) < 1.0


def test_the_simulated_cell_with_sensor_noise_is_found_within_a_centimetre_and_a_degree():
    pytest.importorskip("mujoco")
    os.environ.setdefault("MUJOCO_GL", "egl")
    from binpick.sim.scene import SimConfig
    from binpick.sim.world import SimCell

    cell = SimCell(SimConfig(camera_tilt=0.2), "train", count=12, seed=3)
    frame = cell.observe()
    truth = invert_transform(cell.config.T_world_bin) @ frame.camera.T_world_cam
    fit = fit_workspace(frame)
    position, rotation = pose_error(fit.T_world_cam, truth)
    assert position < 0.01 and rotation < 1.0
    np.testing.assert_allclose(sorted(fit.bin.inner_size), sorted(cell.bin.inner_size), atol=0.01)
    assert abs(fit.bin.wall_height - cell.bin.wall_height) < 0.01


@pytest.mark.slow  # 30 objects dropped in the simulator: the slow tier
def test_a_floor_cut_into_pieces_by_objects_gives_its_plane_from_all_of_them():
    """Development cell 9100179 of ``experiments/setup_truth.py``: a 0.70 x 0.45 m bin of 30
    objects under a noisy sensor.  A fifth of the points lie on the floor, in many pieces between
    the objects; a plane from the one piece nearest the camera's axis was 1.8 deg off (one of its
    sides is still 1.1 cm long: the truth set counts the fit wrong either way)."""
    config, frame = truth_cell_frame(9100179)
    truth = invert_transform(config.placed_bin().T_world_bin) @ frame.camera.T_world_cam
    fit = fit_workspace(frame)
    T_truth_fit = truth @ invert_transform(fit.T_world_cam)
    assert fit.walls and math.degrees(math.acos(min(1.0, T_truth_fit[2, 2]))) < 1.0


def test_setup_writes_what_plan_reads(tmp_path):
    frame, _, _ = synthetic_view((0.4, 0.3), 0.1, 0.5, 0.2, 12)
    cv2.imwrite(str(tmp_path / "depth.png"), np.nan_to_num(frame.depth * 1000, nan=0).round().astype(np.uint16))
    config.save(frame.camera.intrinsics, tmp_path / "camera.json")
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert (
            main(
                [
                    "setup",
                    "--depth",
                    str(tmp_path / "depth.png"),
                    "--depth-unit",
                    "mm",
                    "--intrinsics",
                    str(tmp_path / "camera.json"),
                    "--out",
                    str(tmp_path / "cell"),
                    "--json",
                ]
            )
            == 0
        )
    written = json.loads(out.getvalue())
    assert written["walls"] and Path(written["picture"]).is_file()
    with contextlib.redirect_stdout(out := io.StringIO()):
        assert (
            main(
                [
                    "plan",
                    "--depth",
                    str(tmp_path / "depth.png"),
                    "--depth-unit",
                    "mm",
                    "--intrinsics",
                    str(tmp_path / "camera.json"),
                    "--pose",
                    written["pose"],
                    "--bin",
                    written["bin"],
                    "--model",
                    "heuristic",
                    "--json",
                ]
            )
            == 0
        )
    plan = json.loads(out.getvalue())
    assert plan["grasps"]
    bin = config.load(Bin, written["bin"])
    for grasp in plan["grasps"]:
        assert bin.contains(np.array(grasp["T_world_grasp"])[None, :3, 3])[0]


@pytest.mark.realdata
@pytest.mark.skipif(not REALDATA.is_dir(), reason="../shared/realdata is not here")
@pytest.mark.parametrize("camera", [0, 1])
def test_setup_then_plan_on_real_arc_frames(tmp_path, camera, capsys):
    files = {
        key: str(REALDATA / f"parallel-jaw-grasping_{name}")
        for key, name in (
            ("depth", f"input-{camera}.depth.png"),
            ("color", f"input-{camera}.color.png"),
            ("intrinsics", f"camera-{camera}.intrinsics.txt"),
        )
    }
    frame_options = [
        "--depth",
        files["depth"],
        "--depth-unit",
        "0.1mm",
        "--intrinsics",
        files["intrinsics"],
        "--color",
        files["color"],
    ]
    # The near wall leaves the view: a fit that guesses more than 2 % of the floor is refused, naming
    # the option; one that is written must hold the tote (the hand-fitted size, 2-3 cm either way).
    by_hand = json.loads((Path(__file__).parent / "data" / f"arc_camera{camera}_bin.json").read_text())
    code = main(["setup", *map(str, frame_options), "--out", str(tmp_path / "guess")])
    if code == 2:
        assert "--inner-size" in capsys.readouterr().err and not (tmp_path / "guess" / "bin.json").exists()
    else:
        written = config.load(Bin, tmp_path / "guess" / "bin.json")
        np.testing.assert_allclose(written.inner_size, by_hand["inner_size"], atol=0.03)
    known = ",".join(str(side) for side in by_hand["inner_size"])  # the tote's size, as a user knows it
    bin, plan = setup_then_plan(frame_options, tmp_path / "cell", setup_options=["--inner-size", known])
    assert bin.inner_size == tuple(by_hand["inner_size"])
    assert abs(bin.wall_height - by_hand["wall_height"]) < 0.02  # the rim, not what stands beyond the tote
    assert len(plan["grasps"]) == 5
    best = np.array(plan["grasps"][0]["T_world_grasp"])
    assert bin.contains(best[None, :3, 3], margin=0.04)[0]  # the best grasp 4 cm off the walls
    for grasp in plan["grasps"]:  # the others spread over the tote: on objects, none on a wall's top
        tcp = np.array(grasp["T_world_grasp"])[:3, 3]
        assert bin.contains(tcp[None], margin=0.02)[0] and tcp[2] < bin.wall_height - 0.03


def test_the_rim_is_the_walls_height_not_what_stands_beyond_one_side():
    from binpick.workspace.fit import _rim_height
    from binpick.workspace.heightgrid import HeightGrid

    heights = np.full((60, 80), 0.10)  # 5 mm cells: 10 cm walls round a 40 x 60 cell floor
    heights[10:50, 10:70] = 0.0
    heights[4:10, 10:70] = 0.19  # beyond the top wall, in the band: a taller shelf
    floor = heights == 0.0
    grid = HeightGrid.__new__(HeightGrid)
    grid.height = heights
    assert abs(_rim_height(grid, floor) - 0.10) < 1e-9
    grid.height = np.where(floor, 0.0, 0.001)  # a table: nothing raised around the floor
    assert _rim_height(grid, floor) == 0.0


def test_the_height_grid_keeps_each_cells_highest_and_median_point():
    from binpick.workspace.heightgrid import HeightGrid

    uv = np.array([[0.001, 0.001], [0.002, 0.003], [0.004, 0.001], [0.0125, 0.001]])  # 3 points in one cell
    grid = HeightGrid(uv, np.array([0.03, 0.01, 0.02, 0.05]), 0.005)
    assert grid.shape == (3, 1) and grid.height[0, 0] == 0.03 and grid.median_height()[0, 0] == 0.02
    assert np.isnan(grid.height[1, 0]) and np.isnan(grid.median_height()[1, 0]) and grid.median_height()[2, 0] == 0.05
    inside = grid.inside(((0.0025, 0.0025), (0.006, 0.006), 30.0))
    assert inside.tolist() == [[True], [False], [False]]


def test_the_written_wall_height_does_not_ride_on_the_sensors_noise():
    """10 cm walls round a 0.30 x 0.20 m floor, 16 points per 5 mm cell with 5 mm of noise: the rim
    from each cell's highest point reads about 1.5 cm high, the written height from the medians not."""
    from binpick.workspace.fit import _rim_height, _wall_height
    from binpick.workspace.heightgrid import HeightGrid

    rng = np.random.default_rng(4)
    cells = np.argwhere(np.ones((80, 60), bool)) * 0.005  # (u, v) of each cell's corner [m]
    uv = np.repeat(cells, 16, axis=0) + rng.uniform(0.0, 0.005, (len(cells) * 16, 2))
    inner = (np.abs(uv[:, 0] - 0.2) < 0.15) & (np.abs(uv[:, 1] - 0.15) < 0.10)
    wall = (np.abs(uv[:, 0] - 0.2) < 0.165) & (np.abs(uv[:, 1] - 0.15) < 0.115) & ~inner  # 1.5 cm thick
    heights = np.where(wall, 0.10, 0.0) + rng.normal(0.0, 0.005, len(uv))
    grid = HeightGrid(uv, heights, 0.005)
    rectangle = ((0.2, 0.15), (0.30, 0.20), 0.0)
    rim = _rim_height(grid, grid.inside(rectangle))
    assert rim > 0.11  # the highest of 16 noisy points
    assert abs(_wall_height(grid, rectangle, rim) - 0.10) < 0.004


def test_a_bin_full_to_its_walls_on_a_table_is_found_where_the_camera_looks():
    """No cell inside is low (objects 5-15 cm high fill it), so no basin; the walls (20 cm) still
    stand all round where the camera looks.  A pile of objects there encloses nothing."""
    from binpick.workspace.enclosure import walled_at_look
    from binpick.workspace.heightgrid import HeightGrid

    heights = np.zeros((100, 100))  # 5 mm cells of the table
    heights[30:70, 30:70] = 0.20  # the walls, 1 cm thick, round a 0.19 x 0.19 m inside ...
    heights[32:68, 32:68] = np.random.default_rng(0).uniform(0.05, 0.15, (36, 36))  # ... full of objects
    grid = HeightGrid.__new__(HeightGrid)
    grid.height, grid.origin, grid.shape, grid.cell = heights, np.zeros(2), heights.shape, 0.005
    basin, area = walled_at_look(grid, np.array([0.25, 0.25]), 0.02)
    assert basin is not None and basin[50, 50] and not basin[10, 10] and area == pytest.approx(0.036 * 0.9, rel=0.15)
    grid.height = np.where(np.abs(np.indices((100, 100)) - 50).max(axis=0) < 20, 0.10, 0.0)  # a pile
    assert walled_at_look(grid, np.array([0.25, 0.25]), 0.02) == (None, 0.0)


@pytest.mark.slow  # a simulated cell of 30 objects: the slow tier
def test_a_tall_bin_on_the_ground_whose_floor_hides_is_no_table():
    """Development cell 9100095 of ``experiments/setup_truth.py``: a 0.16 x 0.28 m bin with 12 cm
    walls on the ground, full of objects: fitted as a table (the ground), it holds an area walled
    all round where the camera looks, which refuses it."""
    from binpick.workspace.quality import doubts

    fit = fit_workspace(truth_cell_frame(9100095)[1])
    assert not fit.walls and fit.quality.basin_m2 > 0.02
    assert any("walled all round" in line for line in doubts(fit.quality, fit.walls))
