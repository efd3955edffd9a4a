"""A bin standing on the fitted plane: the basin its walls enclose, the doubt that refuses a table
fit holding one; a floor hardly seen; the rim's normal; and the truth set's bins on the ground
fitted or refused, never a table."""

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from binpick.workspace.basin import MIN_AREA, grown, largest_basin
from binpick.workspace.quality import FitQuality, doubts

CELL = 0.005  # [m]


def _ground_with_bin(inner=(0.30, 0.20), wall=0.15, floor=0.015, seed=0) -> np.ndarray:
    """(rows, cols) heights [m]: noisy ground 1 x 0.8 m with a walled bin (walls 1 cm thick) at its middle."""
    rng = np.random.default_rng(seed)
    heights = np.abs(rng.normal(0.0, 0.003, (200, 160)))
    a, b = round(inner[0] / CELL / 2), round(inner[1] / CELL / 2)
    heights[100 - a - 2 : 100 + a + 2, 80 - b - 2 : 80 + b + 2] = wall
    heights[100 - a : 100 + a, 80 - b : 80 + b] = floor + np.abs(rng.normal(0.0, 0.003, (2 * a, 2 * b)))
    return heights


def test_walls_all_round_enclose_a_basin_of_the_floors_area():
    basin, area = largest_basin(_ground_with_bin(), CELL)
    assert basin is not None and area == pytest.approx(0.30 * 0.20, rel=0.02)


def test_a_wall_shadow_and_a_one_cell_gap_in_a_rim_still_enclose_it():
    heights = _ground_with_bin()
    heights[70:130, 60:70] = np.nan  # the floor hidden behind the near wall
    heights[68:70, 80] = 0.0  # a one-cell gap through the rim
    basin, area = largest_basin(heights, CELL)
    assert basin is not None and basin[100, 65] and area == pytest.approx((60 * 40 - 60 * 10) * CELL**2, rel=0.03)


def test_a_side_without_a_wall_or_a_small_hole_in_a_pile_is_no_basin():
    open_side = _ground_with_bin()
    open_side[68:70, 58:102] = 0.0  # one wall is missing: the floor meets the ground
    assert largest_basin(open_side, CELL) == (None, 0.0)
    assert largest_basin(_ground_with_bin(), CELL)[0] is not None
    small = _ground_with_bin(inner=(0.08, 0.08))  # 64 cm2, under the 100 cm2 that count
    assert 0.08 * 0.08 < MIN_AREA and largest_basin(small, CELL)[0] is None


def test_grown_adds_the_margin_all_round():
    basin = np.zeros((60, 60), bool)
    basin[20:40, 20:40] = True
    wider = grown(basin, CELL, margin=0.05)  # 10 cells
    assert wider[10, 30] and wider[49, 30] and not wider[8, 30] and not wider[30, 51]


def _quality(basin_m2: float) -> FitQuality:
    return FitQuality(5.0, 0.4, 0.002, 0.0, (0.0,) * 4, (0.0,) * 4, 0.0, 0.0, basin_m2)


def test_a_table_fit_holding_a_basin_is_refused_naming_the_options():
    found = doubts(_quality(0.05), walls=False)
    assert len(found) == 1 and "0.05 m2 walled all round" in found[0] and "--roi" in found[0] and "--table" in found[0]
    assert doubts(_quality(0.0), walls=False) == []
    assert _quality(0.05).to_dict()["basin_m2"] == 0.05


@pytest.mark.slow
@pytest.mark.parametrize("seed", [9100040, 9100142, 9100145])
def test_the_truth_sets_bins_on_the_ground_are_fitted_or_refused_never_a_table(seed):
    """Three development cells of ``experiments/setup_truth.py`` (bins 12-22 cm high on the ground,
    cameras tilted 0.2-0.4 rad) that used to be fitted as tables without a word."""
    path = Path(__file__).parents[1] / "experiments" / "setup_truth.py"
    spec = importlib.util.spec_from_file_location("setup_truth", path)
    truth = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(truth)
    row = truth.one_cell(seed)
    assert row["verdict"] in ("right", "right (warned)", "refused") and row["wall_height"] > 0.1


def test_a_walled_fit_whose_floor_is_hardly_seen_is_refused_a_table_is_not():
    full = FitQuality(5.0, 0.0004, 0.002, 0.0, (1.0,) * 4, (0.0,) * 4, 0.0, 0.0)
    found = doubts(full, walls=True)
    assert len(found) == 1 and "0.04 % of the points lie on the fitted floor" in found[0] and "--mask" in found[0]
    assert doubts(full, walls=False) == []  # a table: the floor-fraction rule is for walled bins
    assert doubts(FitQuality(5.0, 0.01, 0.002, 0.0, (1.0,) * 4, (0.0,) * 4, 0.0, 0.0), walls=True) == []


def _rim_points(tilt_deg: float, sides=4) -> np.ndarray:
    """Camera-frame points (N, 3) of a 0.30 x 0.20 m bin's rim tops 10 cm above a floor 0.8 m away,
    the rim tilted ``tilt_deg`` about the x axis; ``sides`` < 4 leaves the -x wall out."""
    rng = np.random.default_rng(2)
    u, v = rng.uniform(-0.18, 0.18, 20000), rng.uniform(-0.13, 0.13, 20000)
    ring = (np.abs(u) > 0.15) | (np.abs(v) > 0.10)
    if sides < 4:
        ring &= u > -0.13  # the -x wall and its corners out of view
    u, v = u[ring], v[ring]
    height = 0.10 + np.tan(np.radians(tilt_deg)) * v  # in the floor's frame
    return np.column_stack([u, -v, 0.8 - height])  # plane axes of n = (0, 0, -1): u = x, v = -y


def test_the_rim_gives_the_floor_normal_when_all_four_tops_are_seen():
    from binpick.workspace.rim import rim_plane

    normal, offset, rectangle = np.array([0.0, 0.0, -1.0]), 0.8, ((0.0, 0.0), (0.30, 0.20), 0.0)
    turned, turned_offset = rim_plane(_rim_points(1.0), normal, offset, rectangle, 0.10)
    assert np.degrees(np.arccos(turned @ normal)) == pytest.approx(1.0, abs=0.02)
    assert turned @ np.array([0.0, 0.0, 0.8]) + turned_offset == pytest.approx(0.0, abs=1e-9)  # through the centre
    assert rim_plane(_rim_points(1.0), normal, offset, rectangle, 0.02) is None  # walls too low to trust
    assert rim_plane(_rim_points(1.0, sides=3), normal, offset, rectangle, 0.10) is None  # a side unseen
    assert rim_plane(_rim_points(8.0), normal, offset, rectangle, 0.10) is None  # no plane parallel to the floor
