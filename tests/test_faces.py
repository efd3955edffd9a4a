"""Walls' faces from their tops (binpick.workspace.faces) on hand-made height grids."""

import numpy as np
import pytest

from binpick.workspace.faces import to_wall_faces

CELL = 0.005
ORIGIN = np.array([-0.30, -0.25])  # the grid covers u in [-0.30, 0.30), v in [-0.25, 0.25)


def _grid(shadow: float = 0.0, flare: float = 0.0) -> np.ndarray:
    """Heights [m] of a 0.40 x 0.30 m bin (walls 8 cm) centred at (0, 0): its +u wall's foot in a
    ``shadow`` [m] wide band of unknown cells, or the floor rising over ``flare`` [m] to that wall."""
    rows, cols = np.indices((120, 100))
    u, v = ORIGIN[0] + (rows + 0.5) * CELL, ORIGIN[1] + (cols + 0.5) * CELL
    height = np.where((np.abs(u) <= 0.20) & (np.abs(v) <= 0.15), 0.0, 0.08)
    height[(u > 0.20 - shadow) & (u <= 0.20) & (np.abs(v) <= 0.15)] = np.nan
    ramp = (u > 0.20 - flare) & (u <= 0.20) & (np.abs(v) <= 0.15)
    height[ramp] = 0.08 * (u[ramp] - (0.20 - flare)) / max(flare, 1e-9) * 0.9  # rising, below the rim
    return height


def test_a_side_in_a_walls_shadow_moves_to_the_wall():
    short = ((-0.025, 0.0), (0.35, 0.30), 0.0)  # the floor seen ends 5 cm short of the +u wall
    (cu, cv), (side_u, side_v), _ = to_wall_faces(_grid(shadow=0.05), ORIGIN, CELL, short, 0.08)
    # Each face at the centre of the first wall cell: the cell that holds a face reads as wall, and
    # the face lies anywhere in it (here on its inner edge, so half a cell out on each side).
    assert side_u == pytest.approx(0.40 + CELL) and abs(cu) < 1e-9 and side_v == pytest.approx(0.30 + CELL)


def test_a_flared_wall_keeps_the_floors_edge_and_a_right_fit_stays():
    short = ((-0.025, 0.0), (0.35, 0.30), 0.0)
    (cu, _), (side_u, side_v), _ = to_wall_faces(_grid(flare=0.05), ORIGIN, CELL, short, 0.08)
    assert cu + 0.5 * side_u == pytest.approx(0.15)  # the flared +u side stays at the floor's edge
    assert cu - 0.5 * side_u == pytest.approx(-0.20 - 0.5 * CELL) and side_v == pytest.approx(0.30 + CELL)
    right = ((0.0, 0.0), (0.40 + CELL, 0.30 + CELL), 0.0)  # as the fit's extent gives it
    assert np.allclose(to_wall_faces(_grid(), ORIGIN, CELL, right, 0.08)[1], (0.40 + CELL, 0.30 + CELL))
