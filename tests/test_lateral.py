"""The model-based controller C_bc on analytic depth windows, against values computed by hand."""

import math
from dataclasses import replace

import numpy as np
import pytest

from binpick.gripper import Gripper
from binpick.lateral import ControllerMode, LateralConfig, LateralController, Rejection, first_contact_angle
from binpick.ortho import OrthoImage, OrthoSpec
from binpick.workspace import Bin

P = 320.0  # px/m
SPEC = OrthoSpec((0.5, 0.5), P, (-0.05, 0.5))  # 160 x 160 cells; (0, 0) is a cell corner
ROWS, COLS = SPEC.shape
X, Y = SPEC.pixel_to_plane(*np.meshgrid(np.arange(ROWS), np.arange(COLS), indexing="ij"))
CELL = 1.0 / P
CFG = LateralConfig(min_grasp_depth=0.0, min_held_height=0.0)
"""Most tests pin angles on planes and random surfaces, where the fingers land on the surface itself
(``too_shallow``) and hold no object (``nothing_held``), both of which return before the angles are
computed; the depth checks have their own tests, with :data:`DEPTH_CHECKED`."""
DEPTH_CHECKED = LateralConfig()
GRIPPER = Gripper()
SHORT = GRIPPER.with_short_fingers()


def image(height) -> OrthoImage:
    return OrthoImage(np.asarray(height, dtype=np.float32), SPEC)


def at_cell_centre(v: float) -> float:
    """The nearest plane coordinate that is a cell centre (so windows sample cells exactly)."""
    return (math.floor(v * P) + 0.5) / P


# ---------------------------------------------------------------- collision model oracle


def _rectangle_polygon(alpha: float, near: float, far: float, half: float) -> np.ndarray:
    u = np.array([math.cos(alpha), math.sin(alpha)])
    n = np.array([math.sin(alpha), -math.cos(alpha)])
    return np.array([near * u - half * n, near * u + half * n, far * u + half * n, far * u - half * n])


def _overlap(poly_a: np.ndarray, poly_b: np.ndarray) -> bool:
    """Separating-axis test for two convex polygons (vertices in order)."""
    for poly in (poly_a, poly_b):
        for i in range(len(poly)):
            edge = poly[(i + 1) % len(poly)] - poly[i]
            axis = np.array([-edge[1], edge[0]])
            pa, pb = poly_a @ axis, poly_b @ axis
            if pa.max() < pb.min() - 1e-12 or pb.max() < pa.min() - 1e-12:
                return False
    return True


def brute_force_alpha(x0, x1, r_z, near, far, half, coarse=2e-3, fine=2e-5):
    """Largest alpha (to within ``fine``) at which the rectangle overlaps the cell (-inf if none).

    Scans down from planar + 1.2 rad in coarse steps, then refines the first overlap found.
    """
    cell = np.array([[x0, -10.0], [x1, -10.0], [x1, r_z], [x0, r_z]])
    hits = lambda alpha: _overlap(_rectangle_polygon(alpha, near, far, half), cell)  # noqa: E731
    for alpha in np.arange(math.pi / 2 + 1.2, math.pi / 2 - 1.2, -coarse):
        if hits(alpha):
            for finer in np.arange(alpha + coarse, alpha - fine, -fine):
                if hits(finer):
                    return finer
    return -math.inf


@pytest.mark.parametrize("seed", range(40))
def test_closed_form_contact_matches_brute_force_rotation(seed):
    rng = np.random.default_rng(seed)
    near, length, half = rng.choice([0.0, 0.04, 0.1]), rng.uniform(0.03, 0.08), rng.uniform(0.01, 0.04)
    far = near + length
    x0 = rng.uniform(half * 0.5, 0.15)
    x1 = x0 + rng.uniform(0.001, 0.03)
    r_z = rng.uniform(-0.02, 0.15)
    expected = brute_force_alpha(x0, x1, r_z, near, far, half)
    got = float(first_contact_angle([x0], [x1], [r_z], near, far, half)[0])
    if expected == -math.inf or expected < math.pi / 2 - 1.2 + 1e-3:
        # No contact within +-1.2 rad of planar: the closed form may still report one further out.
        assert got < math.pi / 2 - 1.2 + 1e-3
    else:
        assert abs(got - expected) < 5e-4, (x0, x1, r_z, near, far, half)


def test_contact_cases_by_hand():
    # Side edge: a point at (0.05, 0.077) against the palm [0.04, 0.10] x 0.028.
    alpha = first_contact_angle([0.05], [0.05], [0.077], 0.04, 0.10, 0.028)[0]
    assert math.isclose(alpha, math.atan2(0.077, 0.05) + math.asin(0.028 / math.hypot(0.05, 0.077)), rel_tol=1e-12)
    # Corner against the face: a wall top out of reach of the finger corner (0.04, 0.013).
    alpha = first_contact_angle([0.02], [0.023], [0.077], 0.0, 0.04, 0.013)[0]
    expected = math.atan2(0.013, 0.04) + math.acos(0.02 / math.hypot(0.04, 0.013))
    assert math.isclose(alpha, expected, rel_tol=1e-12)
    # Fingertip corner on the floor below the TCP: asin(clearance / half) of tilt.
    alpha = first_contact_angle([0.01], [0.02], [-0.003], 0.0, 0.1, 0.013)[0]
    assert math.isclose(math.pi / 2 - alpha, math.asin(0.003 / 0.013), rel_tol=1e-12)
    # Out of reach.
    assert first_contact_angle([0.5], [0.51], [0.05], 0.04, 0.10, 0.028)[0] == -math.inf


# ---------------------------------------------------------------- the controller


def test_flat_floor():
    result = LateralController(GRIPPER, CFG).adapt(image(np.zeros_like(X)), 0.0, 0.0, 0.3, 1)
    assert result.accepted
    assert result.z == CFG.floor_clearance  # surface 0 - grasp depth, raised to the clearance
    assert result.b == 0.0 and result.c == 0.0 and result.beta == 0.0 and result.gamma == 0.0
    # The only thing to hit is the floor, under the fingertips' outer corners.
    b_limit = math.asin(CFG.floor_clearance / (GRIPPER.finger_width / 2 + CFG.collision_margin))
    c_limit = math.asin(CFG.floor_clearance / (GRIPPER.width(1) / 2 + GRIPPER.finger_thickness + CFG.collision_margin))
    np.testing.assert_allclose(result.b_interval, (-b_limit, b_limit), atol=1e-9)
    np.testing.assert_allclose(result.c_interval, (-c_limit, c_limit), atol=1e-9)


@pytest.mark.parametrize("theta", [-0.45, -0.2, 0.1, 0.3])
@pytest.mark.parametrize("a", [0.0, 0.7, -2.0])
def test_plane_tilted_about_the_jaw_axis_gives_beta_theta(theta, a):
    # A plane whose normal is Rz(a) Rx(theta) e_z: height grows along y_grasp with tan(theta).
    y_grasp = -math.sin(a) * X + math.cos(a) * Y
    result = LateralController(GRIPPER, CFG).adapt(image(0.1 + math.tan(theta) * y_grasp), 0.0, 0.0, a, 1)
    assert math.isclose(result.beta, theta, abs_tol=1e-5)
    assert abs(result.gamma) < 1e-5


@pytest.mark.parametrize("theta", [-0.45, -0.2, 0.1, 0.3])
@pytest.mark.parametrize("a", [0.0, 0.7, -2.0])
def test_plane_tilted_about_the_other_axis_gives_gamma_theta(theta, a):
    # Normal Rz(a) Ry(theta) e_z = (sin theta, 0, cos theta): height falls along x_grasp.
    x_grasp = math.cos(a) * X + math.sin(a) * Y
    result = LateralController(GRIPPER, CFG).adapt(image(0.1 - math.tan(theta) * x_grasp), 0.0, 0.0, a, 1)
    assert math.isclose(result.gamma, theta, abs_tol=1e-5)
    assert math.isclose(result.gamma_m, theta, abs_tol=1e-5)
    assert math.isclose(result.gamma_l, theta, abs_tol=1e-5) and math.isclose(result.gamma_r, theta, abs_tol=1e-5)
    assert abs(result.beta) < 1e-5


def test_tilted_plane_angles_are_applied_when_collision_free():
    theta = 0.2
    result = LateralController(GRIPPER, CFG).adapt(image(0.1 - math.tan(theta) * X), 0.0, 0.0, 0.0, 1)
    assert result.accepted
    assert result.c_interval[0] <= theta <= result.c_interval[1]
    assert math.isclose(result.c, theta, abs_tol=1e-5)


MEDIAN = replace(CFG, slope_statistic="median")


@pytest.mark.parametrize("theta", [-0.3, 0.2])
@pytest.mark.parametrize("a", [0.0, 0.7])
def test_median_slopes_give_a_planes_tilt_too(theta, a):
    y_grasp = -math.sin(a) * X + math.cos(a) * Y
    x_grasp = math.cos(a) * X + math.sin(a) * Y
    controller = LateralController(GRIPPER, MEDIAN)
    across = controller.adapt(image(0.1 + math.tan(theta) * y_grasp), 0.0, 0.0, a, 1)
    along = controller.adapt(image(0.1 - math.tan(theta) * x_grasp), 0.0, 0.0, a, 1)
    assert math.isclose(across.beta, theta, abs_tol=1e-4) and abs(across.gamma) < 1e-4
    assert math.isclose(along.gamma_m, theta, abs_tol=1e-4) and abs(along.beta) < 1e-4


def test_median_slopes_ignore_a_neighbours_step_that_tilts_the_mean():
    # A flat box on the floor with a taller neighbour's edge inside the gradient window (+y side):
    # the mean slope across the jaws leans b, the median of the cells (mostly flat) does not.
    height = np.zeros_like(X)
    height[(np.abs(X) <= 0.015) & (np.abs(Y) <= 0.02)] = 0.03
    height[Y > 0.035] = 0.06
    mean = LateralController(GRIPPER, CFG).adapt(image(height), 0.0, 0.0, 0.0, 2)
    median = LateralController(GRIPPER, MEDIAN).adapt(image(height), 0.0, 0.0, 0.0, 2)
    assert abs(mean.beta) > 0.1
    assert median.beta == 0.0 and median.gamma_m == 0.0


def test_zero_gains_tilt_only_as_far_as_collisions_require():
    theta = 0.2  # a tilted plane: b and c would follow it ...
    plane = image(0.1 - math.tan(theta) * X + math.tan(theta) * Y)
    upright = LateralController(GRIPPER, replace(CFG, b_gain=0.0, c_gain=0.0))
    result = upright.adapt(plane, 0.0, 0.0, 0.0, 1)
    assert math.isclose(result.beta, theta, abs_tol=1e-4) and result.accepted
    # ... but with zero gains they are the collision-free values closest to upright: the fingers
    # must not dig into the plane, so each leans by the least that keeps them clear of it.
    for angle, (lo, hi) in ((result.b, result.b_interval), (result.c, result.c_interval)):
        assert lo <= angle <= hi and math.isclose(abs(angle), min(abs(lo), abs(hi)) if lo > 0 or hi < 0 else 0.0)
    walled = upright.adapt(
        image(_wall(at_cell_centre(0.0) + 6.5 * CELL)), at_cell_centre(0.0), at_cell_centre(0.0), 0.0, 1
    )
    short = LateralController(SHORT, replace(CFG, b_gain=0.0, c_gain=0.0))
    beside_wall = short.adapt(
        image(_wall(at_cell_centre(0.0) + 6.5 * CELL)), at_cell_centre(0.0), at_cell_centre(0.0), 0.0, 1
    )
    assert walled.b == 0.0  # normal fingers clear the wall upright
    assert beside_wall.accepted and math.isclose(beside_wall.b, beside_wall.b_interval[0]) and beside_wall.b > 0
    with pytest.raises(ValueError, match="gain"):
        LateralConfig(b_gain=-1.0)
    with pytest.raises(ValueError, match="slope_statistic"):
        LateralConfig(slope_statistic="mode")


def test_box_between_the_jaws_keeps_c_near_zero():
    height = np.zeros_like(X)
    box = (np.abs(X) <= 0.015) & (np.abs(Y) <= 0.03)
    height[box] = 0.04
    result = LateralController(GRIPPER, CFG).adapt(image(height), 0.0, 0.0, 0.0, 2)  # 5.5 cm opening
    assert result.accepted
    assert abs(result.c) < 1e-6 and abs(result.b) < 1e-6
    assert math.isclose(result.surface_height, 0.04, abs_tol=1e-6)
    assert math.isclose(result.z, 0.04 - CFG.grasp_depth, abs_tol=1e-6)
    # Both jaw sides are depth steps: nothing visible, so gamma is the mean gradient (0 here).
    assert result.gamma_l < -CFG.step_slope and result.gamma_r > CFG.step_slope


def _box_with_neighbour_under_a_pad(neighbour_height: float) -> np.ndarray:
    """A 4 cm box between the jaws of primitive 2 (5.5 cm) and a neighbour under the right finger pad."""
    height = np.zeros_like(X)
    height[(np.abs(X) <= 0.015) & (np.abs(Y) <= 0.03)] = 0.04
    height[(X >= 0.029) & (X <= 0.06) & (np.abs(Y) <= 0.03)] = neighbour_height
    return height


@pytest.mark.parametrize("neighbour", [0.035, 0.04, 0.05])
def test_finger_landing_near_the_grasp_points_height_is_rejected_as_too_shallow(neighbour):
    result = LateralController(GRIPPER, DEPTH_CHECKED).adapt(
        image(_box_with_neighbour_under_a_pad(neighbour)), 0.0, 0.0, 0.0, 2
    )
    assert result.rejection is Rejection.TOO_SHALLOW
    assert math.isclose(result.stop_height, neighbour + DEPTH_CHECKED.floor_clearance, abs_tol=1e-6)
    assert result.surface_height - result.stop_height < DEPTH_CHECKED.min_grasp_depth
    # Off, the same grasp is accepted (the jaws would close over the box's top).
    off = LateralController(GRIPPER, CFG).adapt(image(_box_with_neighbour_under_a_pad(neighbour)), 0.0, 0.0, 0.0, 2)
    assert off.rejection is not Rejection.TOO_SHALLOW


@pytest.mark.parametrize("wall_height", [0.0, 0.02, 0.08])
def test_the_depth_check_counts_what_is_under_a_pad_whatever_the_wall_height(wall_height):
    # A bin with low walls: the 5 cm neighbour under the right pad stands above the rim. Away from
    # the walls, it is an object, not rim paint: the grasp is too shallow however high the walls are.
    low = Bin((0.25, 0.2), wall_height)
    result = LateralController(GRIPPER, DEPTH_CHECKED).adapt(
        image(_box_with_neighbour_under_a_pad(0.05)), 0.0, 0.0, 0.0, 2, bin=low
    )
    assert result.rejection is Rejection.TOO_SHALLOW


def test_rim_paint_under_a_pad_next_to_a_wall_is_not_an_object():
    # The grasp's pads (5.5 cm opening, 1 cm thick) reach the walls at 3.75 cm either side; the planner
    # paints the outside of the bin with the wall height, and one column of it lies under each pad.
    x0 = at_cell_centre(0.0)
    bin = Bin((0.075, 0.2), 0.035, T_world_bin=np.array([[1, 0, 0, x0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]]))
    height = np.zeros_like(X)
    height[(np.abs(X - x0) <= 0.015) & (np.abs(Y) <= 0.03)] = 0.04
    height[np.abs(X - x0) > 0.0375 - CELL] = 0.035
    controller = LateralController(GRIPPER, DEPTH_CHECKED)
    assert controller.adapt(image(height), x0, 0.0, 0.0, 2, bin=bin).rejection is not Rejection.TOO_SHALLOW
    # The same paint counts as an object where no wall is near (a wider bin): then the pads land on it.
    wide = controller.adapt(image(height), x0, 0.0, 0.0, 2, bin=Bin((0.2, 0.2), 0.035))
    assert wide.rejection is Rejection.TOO_SHALLOW


def test_finger_landing_well_below_the_grasp_point_is_accepted():
    # The neighbour raises the stop (1 cm + clearance above the floor) but the fingertips still end
    # 4 cm - 1.3 cm below the box's top.
    result = LateralController(GRIPPER, DEPTH_CHECKED).adapt(
        image(_box_with_neighbour_under_a_pad(0.01)), 0.0, 0.0, 0.0, 2
    )
    assert result.accepted
    assert result.surface_height - result.stop_height > DEPTH_CHECKED.min_grasp_depth


PLATES = replace(DEPTH_CHECKED, min_held_height=0.0)
"""The depth check alone, for 5 mm plates (thinner than the held check's 8 mm)."""


def test_flat_object_kept_shallow_by_the_floor_is_not_rejected_as_too_shallow():
    # A 5 mm plate: the floor keeps the TCP at the clearance, 2 mm below the plate's top; a 0.5 mm
    # bump under a pad raises the stop by 0.5 mm, which leaves more than half the depth the floor allows.
    height = np.zeros_like(X)
    height[(np.abs(X) <= 0.015) & (np.abs(Y) <= 0.03)] = 0.005
    assert LateralController(GRIPPER, PLATES).adapt(image(height), 0.0, 0.0, 0.0, 2).accepted
    # By default a plate thinner than min_held_height is as much as real depth noise: not grasped.
    held = LateralController(GRIPPER, DEPTH_CHECKED).adapt(image(height), 0.0, 0.0, 0.0, 2)
    assert held.rejection is Rejection.NOTHING_HELD
    height[(X >= 0.029) & (X <= 0.06) & (np.abs(Y) <= 0.03)] = 0.0005
    result = LateralController(GRIPPER, PLATES).adapt(image(height), 0.0, 0.0, 0.0, 2)
    assert result.stop_height > result.z
    assert result.accepted
    # A 3 mm bump leaves no depth at all: rejected.
    height[(X >= 0.029) & (X <= 0.06) & (np.abs(Y) <= 0.03)] = 0.003
    assert LateralController(GRIPPER, PLATES).adapt(image(height), 0.0, 0.0, 0.0, 2).rejection is Rejection.TOO_SHALLOW


def test_flat_object_on_a_floor_tilted_against_the_image_plane_is_kept_above_the_floor():
    """A tilted camera's plane (Bin.facing_camera): the floor rises 5 cm per 10 cm across the image
    and lies 3 cm above the plane at the grasp.  z keeps floor_clearance above that floor (not above
    the plane, which is below the floor), so the 5 mm plate is not too shallow."""
    floor = 0.03 + 0.5 * X
    height = floor.copy()
    plate = (np.abs(X) <= 0.015) & (np.abs(Y) <= 0.03)
    height[plate] += 0.005
    tilted = Bin(wall_height=0.0, wall_thickness=0.0, floor_plane=(0.03, 0.5, 0.0))
    controller = LateralController(GRIPPER, PLATES)
    result = controller.adapt(image(height), 0.0, 0.0, math.pi / 2, 2, bin=tilted)
    assert result.z == pytest.approx(0.03 + PLATES.floor_clearance)
    assert result.rejection is not Rejection.TOO_SHALLOW
    # Without the floor plane the TCP would go 2.5 cm below the floor and the fingers stop on it.
    flat = controller.adapt(image(height), 0.0, 0.0, math.pi / 2, 2, bin=Bin(wall_height=0.0, wall_thickness=0.0))
    assert flat.z < 0.03 and flat.rejection is Rejection.TOO_SHALLOW


def _wall(distance: float, height: float = 0.08, side: float = 1.0, axis: str = "y") -> np.ndarray:
    """Floor with a plateau of ``height`` beyond ``distance`` from the grasp point on one side."""
    coordinate = Y if axis == "y" else X
    return np.where(side * coordinate >= distance, height, 0.0)


def test_wall_beside_short_fingers_matches_the_closed_form_and_b_turns_away():
    # Grasp point at a cell centre, wall edge on a cell boundary 2 cm (6.4 cells... use 6.5) away.
    x0, y0 = at_cell_centre(0.0), at_cell_centre(0.0)
    edge = y0 + 6.5 * CELL
    result = LateralController(SHORT, CFG).adapt(image(_wall(edge)), x0, y0, 0.0, 1)
    z = CFG.floor_clearance
    r_z = 0.08 - z
    r_x = edge - y0
    palm = SHORT.palm_half_depth + CFG.collision_margin
    # The palm (2.8 cm half depth) reaches over the wall at 2 cm: its lower corner A = (d_l, r),
    # at rho = |A| and delta = atan(r / d_l) from the axis, must swing clear of the wall's face,
    # which it meets below the wall's top: alpha = delta + acos(r_x / rho).
    rho = math.hypot(SHORT.finger_length, palm)
    assert math.sqrt(rho**2 - r_x**2) < r_z
    alpha = math.atan2(palm, SHORT.finger_length) + math.acos(r_x / rho)
    expected_lo = alpha - math.pi / 2
    assert expected_lo > 0  # a planar grasp would hit the wall ...
    assert math.isclose(result.b_interval[0], expected_lo, abs_tol=1e-7)  # heights are float32
    assert result.accepted and result.b >= expected_lo - 1e-12  # ... so b leans the palm away (-y)
    assert result.b_interval[0] > 0 and result.b > 0


def test_same_wall_with_normal_fingers_allows_planar():
    x0, y0 = at_cell_centre(0.0), at_cell_centre(0.0)
    result = LateralController(GRIPPER, CFG).adapt(image(_wall(y0 + 6.5 * CELL)), x0, y0, 0.0, 1)
    assert result.accepted and result.b_interval[0] < 0 < result.b_interval[1]
    # Here the finger's side edge meets the wall top: alpha = phi + asin(w / L).
    r_x, r_z = 6.5 * CELL, 0.08 - CFG.floor_clearance
    finger = GRIPPER.finger_width / 2 + CFG.collision_margin
    expected = math.atan2(r_z, r_x) + math.asin(finger / math.hypot(r_x, r_z)) - math.pi / 2
    assert math.isclose(result.b_interval[0], expected, abs_tol=1e-7)  # heights are float32


def test_wall_along_the_jaw_axis_bounds_c_and_c_turns_away():
    x0, y0 = at_cell_centre(0.0), at_cell_centre(0.0)
    edge = x0 + 13.5 * CELL  # 4.2 cm: beyond the fingers of primitive 1 (2 + 1 + 0.3 cm)
    # A 4.5 cm tall block between the jaws lifts the TCP to 2.5 cm, so that the finger on the far
    # side does not dig into the floor when the gripper leans away from the wall (at the floor it
    # would: a correct rejection, checked below).
    cube = (np.abs(X - x0) <= 0.012) & (np.abs(Y - y0) <= 0.012)
    height = np.maximum(_wall(edge, axis="x"), np.where(cube, 0.045, 0.0))
    result = LateralController(SHORT, CFG).adapt(image(height), x0, y0, 0.0, 1)
    assert math.isclose(result.z, 0.045 - CFG.grasp_depth, abs_tol=1e-6)
    r_x, r_z = 13.5 * CELL, 0.08 - result.z
    # From 2.5 cm up the wall's top corner is nearer to the TCP than the palm's lower corner
    # (L < |(d_l, r)|): the palm's bottom edge meets it, alpha = phi + acos(d_l / L).
    palm = SHORT.palm_half_length + CFG.collision_margin
    length = math.hypot(r_x, r_z)
    assert SHORT.finger_length < length < math.hypot(SHORT.finger_length, palm)
    alpha = math.atan2(r_z, r_x) + math.acos(SHORT.finger_length / length)
    assert math.isclose(result.c_interval[1], math.pi / 2 - alpha, abs_tol=1e-7)  # heights are float32
    assert result.c_interval[1] < 0  # planar collides: c must lean the palm towards -x, away
    assert result.accepted and result.c <= result.c_interval[1] + 1e-12 and result.c < 0
    assert result.b_interval[0] < 0 < result.b_interval[1]  # with c leaning away, b is free
    # Without the cube the TCP is at the floor: leaning 0.4 rad away would push the far fingertip
    # 0.033 * sin(0.4) = 1.3 cm into the floor, so no orientation is collision free.
    at_floor = LateralController(SHORT, CFG).adapt(image(_wall(edge, axis="x")), x0, y0, 0.0, 1)
    assert at_floor.rejection is not None and not at_floor.collision_free


def test_slot_too_narrow_for_any_tilt_is_rejected_with_a_reason():
    x0, y0 = at_cell_centre(0.0), at_cell_centre(0.0)
    height = np.maximum(_wall(y0 + 3.5 * CELL), _wall(-(y0 - 3.5 * CELL), side=-1.0))
    result = LateralController(SHORT, CFG).adapt(image(height), x0, y0, 0.0, 1)
    assert result.rejection is Rejection.NO_COLLISION_FREE_B
    planar = LateralController(SHORT, CFG).adapt(image(height), x0, y0, 0.0, 1, mode="planar")
    assert planar.accepted and not planar.collision_free and planar.b == 0 and planar.c == 0
    strict = LateralController(SHORT, replace(CFG, reject_planar_collisions=True)).adapt(
        image(height), x0, y0, 0.0, 1, mode=ControllerMode.PLANAR
    )
    assert strict.rejection is Rejection.NO_COLLISION_FREE_B


def test_undercut_on_one_side_leans_towards_the_visible_side():
    # Left of the grasp a ramp rising with slope 0.3 rad up to the centre; at x > 0 a sheer drop
    # (an undercut or vertical face: the camera cannot see its normal).
    slope = math.tan(0.3)
    height = np.where(X <= 0, 0.06 + slope * X, 0.0)
    height = np.maximum(height, 0.0)
    x0 = y0 = 0.0
    result = LateralController(GRIPPER, CFG).adapt(image(height), x0, y0, 0.0, 3)
    assert math.isclose(result.gamma_l, -0.3, abs_tol=2e-3)  # faces the visible ramp
    assert result.gamma_r > CFG.step_slope  # the step: not visible
    rho = CFG.certainty
    expected = (result.gamma_m + rho * result.gamma_l) / (1 + rho)  # the paper's second case
    assert math.isclose(result.gamma, expected, abs_tol=1e-12)
    assert result.gamma < result.gamma_m  # leaning towards the ramp's normal


def test_gamma_is_continuous_as_a_face_turns_into_a_step():
    # A box edge whose face slope grows from gentle to vertical: gamma must not jump.
    controller = LateralController(GRIPPER, CFG)
    gammas = []
    for run in np.linspace(0.03, 0.0005, 120):  # horizontal run of the right face [m]
        height = np.clip(0.04 * (0.02 + run - X) / run, 0.0, 0.04) * (X >= 0) + 0.04 * (X < 0)
        gammas.append(controller.adapt(image(height), 0.0, 0.0, 0.0, 3).gamma)
    assert np.max(np.abs(np.diff(gammas))) < 0.05


def test_holes_do_not_change_a_plane_and_no_nan_escapes():
    rng = np.random.default_rng(3)
    height = 0.1 + math.tan(0.25) * Y
    height[rng.random(height.shape) < 0.2] = np.nan
    result = LateralController(GRIPPER, CFG).adapt(image(height), 0.0, 0.0, 0.0, 1)
    assert math.isclose(result.beta, 0.25, abs_tol=1e-4)
    assert np.isfinite([result.z, result.b, result.c, *result.b_interval, *result.c_interval]).all()


@pytest.mark.parametrize("fill", [np.nan, np.inf, -np.inf])
def test_all_missing_window_is_rejected_cleanly(fill):
    result = LateralController(GRIPPER, CFG).adapt(image(np.full(X.shape, fill)), 0.0, 0.0, 0.0, 1)
    assert result.rejection is Rejection.TOO_LITTLE_DEPTH
    assert np.isfinite([result.b, result.c]).all()


def test_extreme_values_give_rejection_or_finite_output():
    controller = LateralController(GRIPPER, CFG)
    high = controller.adapt(image(np.full(X.shape, 1e4)), 0.0, 0.0, 0.0, 1)
    assert high.rejection is Rejection.OUT_OF_REACH
    spiky = np.zeros_like(X)
    spiky[::7, ::5] = 1e3
    spiky[3::11, ::3] = -1e3
    result = controller.adapt(image(spiky), 0.0, 0.0, 0.0, 1)
    assert result.rejection is not None or np.isfinite([result.z, result.b, result.c]).all()
    assert np.isfinite([result.b, result.c]).all()


def test_grasp_near_the_bin_edge_is_rejected_as_outside_bin():
    bin = Bin((0.28, 0.18), 0.08)
    # The fingertip rule alone: the wall check (on by default) would reject the grasp first, as a
    # wall collision.
    controller = LateralController(GRIPPER, replace(CFG, wall_check=False))
    assert controller.adapt(image(np.zeros_like(X)), 0.0, 0.0, 0.0, 1, bin=bin).accepted
    # The jaw axis along x: at x = 0.13 the outer fingertip (0.02 + 0.01 m out) leaves the bin.
    assert controller.adapt(image(np.zeros_like(X)), 0.13, 0.0, 0.0, 1, bin=bin).rejection is Rejection.OUTSIDE_BIN
    # Turned by 90 degrees the fingers fit.
    assert controller.adapt(image(np.zeros_like(X)), 0.13, 0.0, math.pi / 2, 1, bin=bin).accepted


def test_angles_are_clipped_to_the_maximum_lateral_angle():
    result = LateralController(GRIPPER, replace(CFG, max_lateral_angle=0.1)).adapt(
        image(0.1 - math.tan(0.3) * X), 0.0, 0.0, 0.0, 1
    )
    assert math.isclose(result.gamma, 0.3, abs_tol=1e-5)
    assert result.c <= 0.1 + 1e-12


def test_gripper_validation_and_variants():
    assert SHORT.finger_length == 0.04 < Bin().wall_height < GRIPPER.finger_length
    with pytest.raises(ValueError, match="primitive widths"):
        Gripper(primitive_widths=(0.02, 0.1))
    with pytest.raises(ValueError, match="implausible"):
        Gripper(finger_length=100.0)
    with pytest.raises(ValueError, match="does not exist"):
        GRIPPER.width(7)


@pytest.mark.parametrize("slopes", [(0.3, 0.25), (-0.35, 0.2), (0.15, -0.4)])
@pytest.mark.parametrize("a", [0.0, 0.9])
def test_obliquely_tilted_plane_gives_the_gripper_axis_along_its_normal(slopes, a):
    """Both angles at once: the pose's approach axis is the plane's normal (not only each section's)."""
    from binpick.geometry import Pose

    s_x, s_y = slopes  # slopes along the grasp frame's x (jaws) and y
    x_grasp = math.cos(a) * X + math.sin(a) * Y
    y_grasp = -math.sin(a) * X + math.cos(a) * Y
    for config in (CFG, MEDIAN):
        result = LateralController(GRIPPER, config).adapt(image(0.1 + s_x * x_grasp + s_y * y_grasp), 0.0, 0.0, a, 1)
        assert result.accepted
        axis = Pose(0.0, 0.0, result.z, a, result.b, result.c).to_matrix()[:3, 2]
        rotated_normal = np.array([-s_x, -s_y, 1.0]) / math.sqrt(1 + s_x**2 + s_y**2)
        normal = np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]]) @ rotated_normal
        assert math.degrees(math.acos(min(1.0, float(axis @ normal)))) < 0.05
        # the section angle along the jaws is the plane's slope there, as in the paper
        assert math.isclose(math.atan(math.tan(result.c) / math.cos(result.b)), math.atan(-s_x), abs_tol=1e-4)


def test_fingertip_corners_follow_the_pose_convention():
    from binpick.geometry import Pose

    controller = LateralController(GRIPPER, CFG)
    x, y, a, b, c, width = 0.01, -0.02, 0.7, 0.3, -0.4, 0.055
    xs, ys, dz = controller.fingertip_corners(x, y, a, b, c, width)
    T = Pose(x, y, 0.0, a, b, c).to_matrix()
    half, inner, outer = 0.5 * GRIPPER.finger_width, 0.5 * width, 0.5 * width + GRIPPER.finger_thickness
    local = np.array([[px, py, 0.0, 1.0] for py in (half, -half) for px in (inner, outer, -inner, -outer)])
    expected = (T @ local.T).T
    np.testing.assert_allclose(np.stack([xs, ys, dz], axis=1), expected[:, :3], atol=1e-12)


def test_a_tilted_grasp_near_the_floor_keeps_every_fingertip_corner_above_it():
    # A wedge rising 0.3 m/m along the jaws, 1 cm high at the grasp point: the surface asks for c of
    # about 0.3 rad, which would put the lower fingertip (3.75 cm out) about 1 cm below the floor.
    height = np.where((np.abs(X) <= 0.05) & (np.abs(Y) <= 0.03), np.clip(0.01 + 0.3 * X, 0.0, None), 0.0)
    bin = Bin((0.4, 0.4), 0.0)
    unchecked = LateralController(GRIPPER, replace(CFG, fingertip_floor_check=False))
    unchecked = unchecked.adapt(image(height), 0.0, 0.0, 0.0, 2, bin=bin)
    controller = LateralController(GRIPPER, replace(CFG, fingertip_floor_keep_tilt=False))  # the tilt reduced
    result = controller.adapt(image(height), 0.0, 0.0, 0.0, 2, bin=bin)
    assert result.accepted and abs(result.gamma) > 0.2  # the surface's slope is what asks for the tilt
    assert unchecked.c == pytest.approx(result.gamma, abs=1e-9)  # unchecked: the tilt asked for
    _, _, dz_wanted = controller.fingertip_corners(0.0, 0.0, 0.0, 0.0, result.gamma, 0.055)
    assert result.z + dz_wanted.min() < -0.005  # the tilt it asked for: a corner 5 mm or more under the floor
    _, _, dz = controller.fingertip_corners(0.0, 0.0, 0.0, result.b, result.c, 0.055)
    assert result.z + dz.min() >= CFG.floor_clearance - 1e-6  # what it returns: every corner above
    assert result.stop_height >= result.z


def test_keeping_the_tilt_over_the_floor_raises_the_tcp_instead():
    # The wedge of the test above: c of about 0.3 rad puts the lower fingertip 1 cm below the floor.
    height = np.where((np.abs(X) <= 0.05) & (np.abs(Y) <= 0.03), np.clip(0.01 + 0.3 * X, 0.0, None), 0.0)
    bin = Bin((0.4, 0.4), 0.0)
    unchecked = LateralController(GRIPPER, replace(CFG, fingertip_floor_check=False))
    unchecked = unchecked.adapt(image(height), 0.0, 0.0, 0.0, 2, bin=bin)
    keep = replace(CFG, fingertip_floor_check=True, fingertip_floor_keep_tilt=True)  # the defaults
    result = LateralController(GRIPPER, keep).adapt(image(height), 0.0, 0.0, 0.0, 2, bin=bin)
    assert result.accepted and abs(result.c) > 0.2  # the tilt kept, the TCP raised until every corner clears
    assert (result.b, result.c) == pytest.approx((unchecked.b, unchecked.c), abs=1e-9)
    _, _, dz = LateralController(GRIPPER, keep).fingertip_corners(0.0, 0.0, 0.0, result.b, result.c, 0.055)
    assert result.z > unchecked.z + 0.005 and result.z + dz.min() == pytest.approx(CFG.floor_clearance, abs=1e-9)
    flat = np.where((np.abs(X) <= 0.05) & (np.abs(Y) <= 0.03), 0.04, 0.0)  # a 4 cm block: no tilt asked
    plain = LateralController(GRIPPER, keep).adapt(image(flat), 0.0, 0.0, 0.0, 2, bin=bin)
    off = LateralController(GRIPPER, replace(CFG, fingertip_floor_check=False))
    assert plain == off.adapt(image(flat), 0.0, 0.0, 0.0, 2, bin=bin)


def test_the_fallback_reduces_a_kept_tilt_that_would_leave_the_grasp_too_shallow():
    from binpick.lateral.fingertips import fingertips_clear

    # c = 0.35 rad with the TCP 6 mm up puts the lower fingertip under the floor; raising the TCP
    # until it clears leaves no depth on a 12 mm object: keep-tilt rejects, the fallback tilts less.
    spec, bin = image(np.zeros_like(X)).spec, Bin((0.4, 0.4), 0.0)
    tilt, planar = (0.0, 0.35, 0.006, (-0.5, 0.5), (-0.5, 0.5)), (0.0, 0.0, 0.0, 0.055)
    keep = replace(CFG, min_grasp_depth=0.01, fingertip_floor_check=True, fingertip_floor_keep_tilt=True)
    *_, rejection = fingertips_clear(GRIPPER, keep, spec, planar, bin, tilt, surface=0.012)
    assert rejection is Rejection.TOO_SHALLOW
    b, c, z, rejection = fingertips_clear(
        GRIPPER, replace(keep, fingertip_floor_fallback=True), spec, planar, bin, tilt, surface=0.012
    )
    assert rejection is None and 0.0 < c < 0.35 and z == pytest.approx(0.006)
    _, _, dz = LateralController(GRIPPER, keep).fingertip_corners(0.0, 0.0, 0.0, b, c, 0.055)
    assert z + dz.min() >= keep.floor_clearance - 1e-6  # every corner still above the floor
    b, c, z, rejection = fingertips_clear(GRIPPER, replace(keep, fingertip_floor_fallback=True), spec, planar, bin,
                                          tilt, surface=0.05)  # fmt: skip
    assert rejection is None and c == 0.35 and z > 0.01  # deep enough: the tilt is kept, the TCP raised


def test_with_floor_contact_a_too_shallow_kept_tilt_is_planned_as_planned_and_reported():
    from types import SimpleNamespace

    spec, bin = image(np.zeros_like(X)).spec, Bin((0.4, 0.4), 0.0)
    keep = replace(CFG, min_grasp_depth=0.01, fingertip_floor_check=True, wall_check=False)
    intervals, planar, pose = SimpleNamespace(b=(-0.5, 0.5), c=(-0.5, 0.5)), (0.0, 0.0, 0.0, 0.055), (0.0, 0.35, 0.006)
    arguments = (spec, planar, bin, pose, intervals, 0.012, ControllerMode.SIX_DOF)
    *_, rejection, touches = LateralController(GRIPPER, keep)._clear_of_floor_and_walls(*arguments)
    assert rejection is Rejection.TOO_SHALLOW and not touches
    contact = LateralController(GRIPPER, replace(keep, fingertip_floor_contact=True))
    b, c, z, rejection, touches = contact._clear_of_floor_and_walls(*arguments)
    assert rejection is None and touches and (b, c, z) == (0.0, 0.35, 0.006)  # as planned, reported


def test_lateral_variants_move_the_desired_angles_and_collisions_still_clip_them():
    from binpick.lateral import LEARNED_VARIANTS

    by_name = {v.name: v for v in LEARNED_VARIANTS}
    theta = 0.2
    plane = image(0.1 - math.tan(theta) * X)  # the model-based controller asks c = theta
    controller = LateralController(GRIPPER, CFG)
    model_based = controller.adapt(plane, 0.0, 0.0, 0.0, 1)
    assert controller.adapt(plane, 0.0, 0.0, 0.0, 1, variant=by_name["model"]) == model_based
    for name, expected_c in (("upright", 0.0), ("c-0.2", 0.0), ("c+0.2", 0.4)):
        result = controller.adapt(plane, 0.0, 0.0, 0.0, 1, variant=by_name[name])
        assert result.accepted and math.isclose(result.c, expected_c, abs_tol=1e-5), name
    # Beside a wall the palm needs b at least its collision-free interval's lower end (> 0): the
    # upright variant gets that smallest b that clears the wall, not 0; every variant stays inside.
    x0, y0 = at_cell_centre(0.0), at_cell_centre(0.0)
    wall = image(_wall(y0 + 6.5 * CELL))
    short = LateralController(SHORT, CFG)
    upright = short.adapt(wall, x0, y0, 0.0, 1, variant=by_name["upright"])
    assert upright.accepted and upright.b_interval[0] > 0.1 and upright.b == upright.b_interval[0]
    for variant in LEARNED_VARIANTS:
        result = short.adapt(wall, x0, y0, 0.0, 1, variant=variant)
        assert result.b_interval[0] <= result.b <= result.b_interval[1], variant.name


def _walled_scene(rng):
    """A 0.30 x 0.22 m bin with 6-12 cm walls painted as rim and twelve boxes up to 7 cm high."""
    from binpick.ortho import OrthoImage, OrthoSpec

    bin = Bin((0.30, 0.22), float(rng.uniform(0.06, 0.12)))
    spec = OrthoSpec.for_bin(bin, 320.0, 0.03)
    x, y = spec.pixel_to_plane(*np.indices(spec.shape))
    height = np.zeros(spec.shape, np.float32)
    for _ in range(12):
        cx, cy, hx, hy = rng.uniform(-0.15, 0.15), rng.uniform(-0.11, 0.11), *rng.uniform(0.01, 0.03, 2)
        box = (np.abs(x - cx) < hx) & (np.abs(y - cy) < hy)
        height[box] = np.maximum(height[box], rng.uniform(0.02, 0.07))
    height[~spec.bin_interior(bin)] = bin.wall_height
    return bin, OrthoImage(height, spec)


def test_with_the_wall_check_no_accepted_grasp_puts_the_gripper_into_a_wall():
    from binpick.lateral.walls import gripper_box_points, lowest_tcp_over_walls

    rng = np.random.default_rng(1)
    into_the_wall = {False: 0, True: 0}
    for _ in range(25):
        bin, image = _walled_scene(rng)
        long_palm = Gripper(finger_length=rng.uniform(0.04, 0.08), palm_half_length=rng.uniform(0.06, 0.10))
        for _ in range(30):  # a third of the grasps 3-7 cm from the x walls, where a long palm reaches over
            x = [rng.uniform(-0.14, 0.14), 0.15 - rng.uniform(0.03, 0.07), rng.uniform(0.03, 0.07) - 0.15][
                rng.integers(3)
            ]
            y, a, primitive = rng.uniform(-0.1, 0.1), rng.uniform(-math.pi / 2, math.pi / 2), int(rng.integers(4))
            points = gripper_box_points(long_palm, long_palm.width(primitive))
            for check in (False, True):
                result = LateralController(long_palm, LateralConfig(wall_check=check)).adapt(
                    image, x, y, a, primitive, bin=bin
                )
                lowest = lowest_tcp_over_walls(points, bin, image.spec.T_world_plane, x, y, a, result.b, result.c, 0.0)
                into_the_wall[check] += result.accepted and lowest > result.z + 1e-6
    assert into_the_wall[False] > 0  # the image-based intervals alone let some through (issue 32)
    assert into_the_wall[True] == 0


def test_the_wall_check_raises_the_tcp_over_a_wall_or_rejects_the_grasp():
    from binpick.lateral.config import Rejection
    from binpick.lateral.walls import clear_of_walls, gripper_box_points, lowest_tcp_over_walls
    from binpick.ortho import OrthoSpec

    bin = Bin((0.28, 0.18), 0.08)
    spec = OrthoSpec.for_bin(bin)
    short = Gripper().with_short_fingers()  # 4 cm fingers, a 12 cm palm
    points = gripper_box_points(short, 0.055)
    x = 0.14 - 0.045  # the palm reaches 1.5 cm over the +x wall with the jaws along x; the fingers do not
    config = LateralConfig(wall_check=True)
    assert lowest_tcp_over_walls(points, bin, spec.T_world_plane, x, 0.0, 0.0, 0.0, 0.0, 0.003) == pytest.approx(
        0.08 + 0.003 - short.finger_length
    )
    assert lowest_tcp_over_walls(points, bin, spec.T_world_plane, 0.0, 0.0, 0.0, 0.0, 0.0, 0.003) == -math.inf
    assert clear_of_walls(points, bin, spec.T_world_plane, (x, 0.0, 0.0, 0.0, 0.0), 0.01, 0.07, config) == (
        pytest.approx(0.043),
        None,
    )  # raised: 2.7 cm below a 7 cm surface is deep enough
    assert clear_of_walls(points, bin, spec.T_world_plane, (x, 0.0, 0.0, 0.0, 0.0), 0.01, 0.05, config)[1] is (
        Rejection.WALL_COLLISION
    )  # raised to 0.7 cm below a 5 cm surface: not
    upright = lowest_tcp_over_walls(points, bin, spec.T_world_plane, x, 0.0, 0.0, 0.0, 0.0, 0.003)
    tilts = [lowest_tcp_over_walls(points, bin, spec.T_world_plane, x, 0.0, 0.0, 0.0, c, 0.003) for c in (-0.3, 0.3)]
    assert max(tilts) > upright + 0.01  # leaning the palm's far end down by 0.3 rad lowers it 1-2 cm over the wall


def test_the_swept_wall_check_follows_a_tilted_finger_in_over_the_wall_top():
    from binpick.lateral.walls import gripper_box_points, lowest_tcp_over_walls
    from binpick.ortho import OrthoSpec

    bin = Bin((0.28, 0.18), 0.08)
    spec = OrthoSpec.for_bin(bin)
    gripper, width = Gripper(), 0.04
    points = gripper_box_points(gripper, width)
    # Jaws along y, the outer finger's face 3 mm inside the +y wall's inner face (y = 0.09).
    y = 0.09 - 0.003 - 0.5 * width - gripper.finger_thickness
    lowest = {
        (c, swept): lowest_tcp_over_walls(points, bin, spec.T_world_plane, 0.0, y, math.pi / 2, 0.0, c, 0.0, swept)
        for c in (-0.2, 0.2)
        for swept in (False, True)
    }
    leaning_in = max((-0.2, 0.2), key=lambda c: lowest[(c, False)])  # its finger's top reaches over the wall
    leaning_out = -leaning_in
    # Leaning away, nothing asks the TCP above the floor, at the end or on the way in.
    assert lowest[(leaning_out, False)] < 0.0 and lowest[(leaning_out, True)] < 0.0
    # Leaning towards the wall, the fingertips came down over its top: 3 mm to go at 0.2 rad is
    # ~1.5 cm of height, so the TCP must stop within a few centimetres of the 8 cm top, higher than
    # the finger's top alone asks.
    assert lowest[(leaning_in, False)] + 0.005 < lowest[(leaning_in, True)] < 0.08


def test_the_swept_wall_check_asks_at_least_what_the_end_pose_asks():
    from binpick.lateral.walls import gripper_box_points, lowest_tcp_over_walls
    from binpick.ortho import OrthoSpec

    rng = np.random.default_rng(3)
    bin = Bin((0.30, 0.20), 0.10)
    spec = OrthoSpec.for_bin(bin)
    gripper = Gripper(palm_half_length=0.08)
    points = gripper_box_points(gripper, 0.055)
    for _ in range(300):  # grasps anywhere in the bin, many near a wall, tilted every way
        x, y = rng.uniform(-0.15, 0.15), rng.uniform(-0.10, 0.10)
        a, b, c = rng.uniform(-math.pi, math.pi), *rng.uniform(-0.5, 0.5, 2)
        end, swept = (
            lowest_tcp_over_walls(points, bin, spec.T_world_plane, x, y, a, b, c, 0.003, way_in)
            for way_in in (False, True)
        )
        assert swept >= end


# ---------------------------------------------------------------- what the jaws hold


HELD_CHECKED = DEPTH_CHECKED  # the default: 8 mm
HELD_UNCHECKED = replace(DEPTH_CHECKED, min_held_height=0.0)


def _noise(seed: int, amplitude: float = 0.001) -> np.ndarray:
    """A bare floor measured with up to ``amplitude`` [m] of depth noise below it."""
    return -np.random.default_rng(seed).uniform(0.0, amplitude, X.shape)


def _noise_bump(seed: int, top: float = 0.006) -> np.ndarray:
    """The same floor with a smooth ``top`` [m] bump of correlated noise at (0, 0), as real sensors
    show on bare walls and floors: passes ``min_centre_height``, and the pads land beside it."""
    return _noise(seed) + top * np.exp(-(X**2 + Y**2) / (2 * 0.005**2))


@pytest.mark.parametrize("seed", range(4))
def test_pads_beside_a_bump_of_depth_noise_hold_nothing(seed):
    held = LateralController(GRIPPER, HELD_CHECKED).adapt(image(_noise_bump(seed)), 0.0, 0.0, 0.3, 0)
    assert held.rejection is Rejection.NOTHING_HELD
    # Without the check the same grasp comes back as a normal grasp at the floor (the check fails today).
    unchecked = LateralController(GRIPPER, HELD_UNCHECKED).adapt(image(_noise_bump(seed)), 0.0, 0.0, 0.3, 0)
    assert unchecked.rejection is None and unchecked.z < 0.005


@pytest.mark.parametrize("box_height", [0.012, 0.02, 0.05])
def test_an_object_between_the_jaws_is_held_over_the_same_noise(box_height):
    height = _noise(7)
    height[(np.abs(X) <= 0.012) & (np.abs(Y) <= 0.03)] = box_height
    result = LateralController(GRIPPER, HELD_CHECKED).adapt(image(height), 0.0, 0.0, 0.0, 2)
    assert result.rejection is None


def test_a_tilted_floor_is_not_ground_to_hold():
    # The floor rises 0.3 rad across the image (a tilted camera's bin): under the higher pad it stands
    # 8 mm above the centre, yet the 12 mm box on it is held; the bump of noise still holds nothing.
    tilted = Bin((0.4, 0.4), 0.0, floor_plane=(0.0, math.tan(0.3), 0.0))
    floor = tilted.floor_height(X, Y)
    height = floor + _noise(3)
    box = (np.abs(X) <= 0.012) & (np.abs(Y) <= 0.03)
    height[box] = floor[box] + 0.012
    # The held check alone: with the fingertip floor check the TCP rises until the tilted pads'
    # corners clear this 17-degree floor by 3 mm, and 12 mm of box is then too shallow to hold.
    controller = LateralController(GRIPPER, replace(HELD_CHECKED, fingertip_floor_check=False))
    assert controller.adapt(image(height), 0.0, 0.0, 0.0, 2, bin=tilted).rejection is None
    bump = controller.adapt(image(floor + _noise_bump(3)), 0.0, 0.0, 0.0, 0, bin=tilted)
    assert bump.rejection is Rejection.NOTHING_HELD
