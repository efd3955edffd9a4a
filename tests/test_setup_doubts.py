"""``binpick setup`` right or refuses: the fit's figures, the doubts that refuse it, and the options
that fix it, on synthetic bins whose truth is known."""

import json
import math

import cv2
import numpy as np
import pytest

from binpick import config
from binpick.camera import Camera, D435_640x480, look_at
from binpick.cli import main
from binpick.errors import SetupRefused
from binpick.geometry import make_transform, rot_z
from binpick.synthetic import SyntheticScene
from binpick.workspace import Bin
from binpick.workspace.fit import fit_workspace
from binpick.workspace.quality import SetupLimits, cautions, check_fit, doubts
from test_workspace_fit import synthetic_view


def _files(folder, frame) -> list:
    """The frame as files, and the frame options that read them."""
    cv2.imwrite(str(folder / "depth.png"), np.nan_to_num(frame.depth * 1000, nan=0).round().astype(np.uint16))
    config.save(frame.camera.intrinsics, folder / "camera.json")
    return ["--depth", folder / "depth.png", "--depth-unit", "mm", "--intrinsics", folder / "camera.json"]


def _setup(options, folder, capsys) -> tuple[int, str]:
    code = main(["setup", *map(str, options), "--out", str(folder)])
    return code, capsys.readouterr().err


def _cut_view():
    """A 0.40 x 0.30 m bin seen so close that its far end leaves the view: (frame, the bin)."""
    bin = Bin((0.40, 0.30), 0.08)
    scene = SyntheticScene.random(np.random.default_rng(4), 6, bin)
    camera = Camera(D435_640x480, look_at((-0.08, -0.02, 0.30), (-0.1, 0.0, 0.0)))
    return scene.render(camera), bin


def test_a_right_fit_has_no_doubt_and_its_figures_say_why():
    frame, _, _ = synthetic_view((0.35, 0.25), 0.06, 0.5, 0.2, 6)
    fit = fit_workspace(frame)
    assert doubts(fit.quality, fit.walls) == []
    quality = fit.quality.to_dict()
    assert quality["below_floor"] < 0.01 and min(quality["rim_coverage"]) > 0.9 and quality["look_offset"] == 0
    assert quality["out_of_view"] == 0 and abs(quality["tilt_deg"] - math.degrees(0.2)) < 1.0
    # The synthetic bin stands on ground of its floor's height: a warning (not a refusal) says so.
    assert (
        max(quality["floor_beyond"]) > 0.9
        and "the floor goes on beyond a fitted wall" in cautions(fit.quality, fit.walls)[0]
    )
    assert cautions(fit.quality, fit.walls, size_known=True) == []


def test_a_bin_out_of_view_is_refused_until_its_size_is_given(tmp_path, capsys):
    frame, bin = _cut_view()
    fit = fit_workspace(frame)
    assert fit.quality.out_of_view > 0.02
    with pytest.raises(SetupRefused, match="--inner-size"):
        check_fit(fit)
    options = _files(tmp_path, frame)
    code, message = _setup(options, tmp_path / "cut", capsys)
    assert code == 2 and "setup refused" in message and "--inner-size" in message and message.count("\n") == 1
    written = json.loads((tmp_path / "cut" / "setup.json").read_text())
    assert written["doubts"] and not (tmp_path / "cut" / "bin.json").exists()
    code, _ = _setup([*options, "--inner-size", "0.40,0.30"], tmp_path / "known", capsys)
    fitted = config.load(Bin, tmp_path / "known" / "bin.json")
    assert code == 0 and fitted.inner_size == (0.40, 0.30)
    # The seen walls place it: the camera stands where it does in the true bin's frame, (-0.08, -0.02)
    # up to the bin's half turn (the fit alone, without the size, would centre it 3 cm off).
    pose = np.array(json.loads((tmp_path / "known" / "pose.json").read_text())["T_world_cam"])
    assert abs(abs(pose[0, 3]) - 0.08) < 0.01 and abs(abs(pose[1, 3]) - 0.02) < 0.01


@pytest.mark.slow
def test_a_steep_floor_is_refused_below_the_tilt_limit():
    frame, _, _ = synthetic_view((0.35, 0.25), 0.06, 0.5, 0.5, 4)  # 29 degrees
    fit = fit_workspace(frame)
    assert doubts(fit.quality, fit.walls) == []
    assert "--max-tilt" in doubts(fit.quality, fit.walls, SetupLimits(max_tilt_deg=20.0))[0]


@pytest.mark.slow
def test_a_table_is_a_table_when_told_and_roi_and_mask_restrict_the_view(tmp_path, capsys):
    frame, _, _ = synthetic_view((0.35, 0.25), 0.06, 0.3, 0.1, 6)
    assert not fit_workspace(frame, table=True).walls
    rows, cols = frame.depth.shape
    region = np.zeros((rows, cols), bool)
    region[3 * rows // 8 : 5 * rows // 8, 3 * cols // 8 : 5 * cols // 8] = True  # inside the bin: no walls
    inside = fit_workspace(frame, region=region, table=True)  # the floor the region leaves, 0.31 x 0.23 m
    whole = fit_workspace(frame).bin.inner_size  # 0.35 x 0.25 m
    assert not inside.walls and inside.bin.inner_size[0] < whole[0] - 0.03
    options = _files(tmp_path, frame)
    mask = np.zeros((rows, cols, 3), np.uint8)
    mask[region] = 255
    cv2.imwrite(str(tmp_path / "mask.png"), mask)
    code, _ = _setup([*options, "--mask", tmp_path / "mask.png", "--table"], tmp_path / "masked", capsys)
    assert code == 0 and json.loads((tmp_path / "masked" / "setup.json").read_text())["walls"] is False


@pytest.mark.parametrize(
    "option, words",
    [
        (["--roi", "10,10,5,5"], "--roi 10,10,5,5 is not a box inside the 640x480 frame"),
        (["--roi", "a,b"], "--roi takes X0,Y0,X1,Y1"),
        (["--inner-size", "0.4"], "--inner-size takes W,H"),
    ],
)
def test_bad_options_are_one_line(option, words, tmp_path, capsys):
    frame, _, _ = synthetic_view((0.35, 0.25), 0.06, 0.3, 0.1, 2)
    code, message = _setup([*_files(tmp_path, frame), *option], tmp_path / "cell", capsys)
    assert code == 2 and words in message and message.count("\n") == 1


def test_a_fit_beside_where_the_camera_looks_is_refused():
    # Two bins a metre apart; the camera looks at the empty ground between them and nearer the small
    # one: whatever is fitted, the camera does not look at it.
    big = Bin((0.45, 0.35), 0.10, T_world_bin=make_transform(rot_z(0.0), (-0.45, 0.0, 0.0)))
    scene = SyntheticScene.random(np.random.default_rng(2), 0, big)
    frame = scene.render(Camera(D435_640x480, look_at((0.1, 0.0, 1.1), (0.1, 0.0, 0.0))))
    fit = fit_workspace(frame)
    assert fit.quality.look_offset > 0.05
    assert any("beside the fitted" in line for line in doubts(fit.quality, fit.walls))


def test_what_enters_the_view_from_its_edge_is_cut_off_a_tables_workspace():
    # A table seen from 0.6 m; a 12 cm tall block (a robot's finger, a fixture) enters the view at its
    # +x edge. The table's workspace stops short of it; without it, the workspace reaches the edge.
    from binpick.synthetic import Box

    table = Bin((1.2, 1.2), 0.0)
    camera = Camera(D435_640x480, look_at((0.0, 0.0, 0.6), (0.0, 0.0, 0.0)))
    edge_x = 0.6 * D435_640x480.width / 2 / D435_640x480.fx  # where the view ends on the table, +x
    block = Box((edge_x, 0.0, 0.06), (0.08, 0.05, 0.06))
    small = Box((0.0, 0.05, 0.015), (0.02, 0.02, 0.015))
    fit = fit_workspace(SyntheticScene(table, (block, small)).render(camera))
    free = fit_workspace(SyntheticScene(table, (small,)).render(camera))
    assert not fit.walls and not free.walls

    def reach(f) -> float:
        """How far along the true world's +x the fitted workspace reaches [m]."""
        T_world_fitted = camera.T_world_cam @ np.linalg.inv(f.T_world_cam)
        half_x, half_y = 0.5 * f.bin.inner_size[0], 0.5 * f.bin.inner_size[1]
        corners = np.array([[sx * half_x, sy * half_y, 0.0, 1.0] for sx in (-1, 1) for sy in (-1, 1)])
        return float((corners @ T_world_fitted.T)[:, 0].max())

    assert reach(fit) < edge_x - 0.07 < reach(free)  # cut back past the block; the free table reaches the edge


def test_walls_are_refused_on_a_bound_that_one_position_cannot_flip():
    """A side's coverage is a share of the positions seen along it: 0.7 of 50 positions is a wall,
    0.7 of 5 is not known to be one (one position less and it is 0.6)."""
    from binpick.stats import wilson_lower
    from binpick.workspace.quality import FitQuality, doubts

    def quality(coverage: float, positions: int) -> FitQuality:
        return FitQuality(
            5.0, 0.1, 0.002, 0.0, (1.0, 1.0, 1.0, coverage), (0.0,) * 4, 0.0, 0.0, 0.0, (40, 40, 30, positions)
        )

    assert doubts(quality(0.7, 50), walls=True) == []
    refused = doubts(quality(0.7, 5), walls=True)
    assert len(refused) == 1 and "3 of the 4 sides" in refused[0] and "of 40, 40, 30, 5 positions" in refused[0]
    assert wilson_lower(1.0, 15) > 0.8 and wilson_lower(0.6, 5) < 0.3 and wilson_lower(0.5, 0) == 0.0
    assert abs(wilson_lower(0.5, 10_000) - 0.5) < 0.01  # many positions: the share itself
