r"""The model-based adaptive primitive C_bc: height z, lateral angles b and c, collision checks.

This implements Sec. III-B and III-C of the paper.  Given an orthographic height image s, a planar
grasp (x, y, a) and a primitive m (pre-shaped width d_m), :meth:`LateralController.adapt` returns
the TCP height z and the angles b, c of the 6-DoF grasp ``Pose(x, y, z, a, b, c)``, or a rejection
with its reason (rejection sampling, step 3 of the primitive: the caller takes the next candidate).

Frames and signs (see :mod:`binpick.geometry`)
----------------------------------------------
Everything is computed in the grasp frame at angle a: x along the jaw axis, y across the jaws,
heights s(x, y) above the image plane.  The orientation is Rz(a) Rx(b) Ry(c), so the grasp axis
(fingertips -> palm) is z_g = (sin c, -sin b cos c, cos b cos c) in the a-rotated frame.
Aligning z_g with the normal (-s_x, -s_y, 1) of a plane s = s_x x + s_y y gives

    tan b = s_y,    tan c = -s_x cos b.

The controller works in two sections: across the jaws (the y-z plane, where z_g makes the angle b)
and along them (the x-z plane, where z_g makes the angle atan(tan c / cos b)).  gamma and the c
interval below are angles in the second section, as in the paper; the pose's c is converted at the
end, tan c = tan(gamma) cos b, so that an obliquely tilted plane gives its normal exactly (the
paper's separate treatment of the two angles leaves the axis off by up to a degree at b, c ~ 0.3).

The paper's printed formulas carry a minus sign on both and integrate along the other image axes;
that is its image convention (jaws along the printed y), not a different method.  Here the jaws
lie along x as in the paper's Fig. 2b, and the tests pin the signs on tilted planes.

Height z (paper: "calculated trivially based on the center distance")
--------------------------------------------------------------------
z = median of the known heights within ``centre_radius`` of the grasp point, minus
``grasp_depth`` (the fingertips go that far below the surface they straddle), and never below
``floor_clearance`` above the floor: the image plane, or, for a plane tilted against the floor (a
tilted camera, :meth:`binpick.workspace.Bin.facing_camera`), the bin's ``floor_plane``.  The median
ignores missing pixels and single outliers.

Angle b (collision avoidance), paper symbol beta
------------------------------------------------
tan(beta) = sum_ij w(y_ij) s_y(ij) / sum_ij w(y_ij) over the known gradients of the window, with
w(y) = exp(-y^2 / (2 sigma^2)), sigma = 1.5 * finger width (paper: N(0, 1.5 finger width)).  The
paper divides by the window area instead of the weight sum; only the weight sum makes a plane tilted
by theta give exactly theta, which the paper's intent ("approximates an orthogonal vector")
requires.

Angle c (grasp quality), paper symbols gamma_l, gamma_r, gamma_m, rho
---------------------------------------------------------------------
G(x) is the gradient s_x averaged over the rows of the jaw strip (|y| <= ``c_strip_half_width``),
for x within the jaws' span |x| <= d_m / 2 + finger thickness.  The left jaw meets the steepest
rising face on its side, the right jaw the steepest falling one:

    omega_l = atan(max_{x<0} G(x)),  omega_r = atan(min_{x>0} G(x))
    gamma_l = -omega_l,  gamma_r = -omega_r         (the c that faces each jaw-side surface)
    gamma_m = -atan(mean s_x over the jaw strip)    (the mean gradient, without weights)

The paper's printed case list is ambiguous (read literally, a flat surface, with gamma_l = -pi/2,
lands in an undercut branch, and its first case adds gamma_m to the jaw-side mean, which doubles
the angle of a tilted plane).  Its stated intent: use both jaw-side angles when both sides are seen
with a finite slope; if one side is an undercut (a depth step that hides the face), lean towards
the visible side with certainty rho; if neither is seen, use the mean gradient.  Our reading makes
that intent a *continuous* map.  Each side gets a visibility

    v = clip((step_slope - |omega|) / (step_slope - visible_slope), 0, 1)

(1 for slopes up to ``visible_slope``, 0 for steps steeper than ``step_slope``), and

    gamma_side = (v_l gamma_l + v_r gamma_r) / (v_l + v_r),   V = max(v_l, v_r)
    gamma      = (gamma_m + rho V gamma_side) / (1 + rho V).

Cases: both sides seen (V = 1): (gamma_m + rho (gamma_l + gamma_r)/2) / (1 + rho); only the left
seen: (gamma_m + rho gamma_l) / (1 + rho), exactly the paper's second case; neither: gamma_m, the
paper's last case.  Properties (tested): flat -> 0; a plane tilted by theta -> theta; mirroring the
window negates gamma; the map is continuous (V gamma_side is bounded and tends to 0 with V).

Options beyond the paper (``LateralConfig``; the paper's reading is the default)
---------------------------------------------------------------------------------
``slope_statistic="median"`` takes the median of the same gradient cells instead of the (weighted)
mean for beta and gamma_m: a plane gives its slope either way (tested), but in clutter the mean is
pulled by the steps between objects, which tilts the gripper where nothing is tilted.
``b_gain`` / ``c_gain`` scale beta / gamma before clipping (0: tilt only as far as the collision
intervals require).  On development scenes (``benchmarks/paired_grasps.py``, the same scenes for
every variant) ``sim-6dof-v7``, trained with the paper's reading, picked more with median slopes and
certainty 0 in every scenario tried (dense clutter, 5 of 20, short fingers, tilted camera), while
zero gains lost the tilted-camera scene.  ``sim-6dof-v8`` is trained with them.  (A card can also
name settings to plan with that differ from those trained with: ``provenance.planning_controller``,
see :func:`binpick.planner.card_controller`.)

Collision-free interval [alpha_min, alpha_max] (paper Fig. 3a)
---------------------------------------------------------------
In each section (across the jaws for b, along them for c) the gripper is the union of two
rectangles in (along, across) coordinates from the TCP (:class:`binpick.gripper.SectionModel`):
the fingers [0, d_l] x [e, w] and the palm [d_l, d_u] x [-r, r] (paper: a rectangle of sides
d_u - d_l and 2r; e is the half width of what the jaws enclose, which is ignored: it is what they
grasp).  Each part meets its own maximum profile along the rotation axis, over its own footprint
on that axis (paper: s_b = max_x s, s_c = max_y s): for b, the finger pads' x range and the palm's
length; for c, the jaw faces' width and the palm's depth.  Profile cell i is a column of material
[x_near, x_far] x (-inf, r_z] in the section, with r_z = h_i - z_t its top above the TCP.  Tilting
the gripper towards it (alpha = the angle between the gripper axis and the horizontal on the
column's side; pi/2 = planar), a rectangle [n, f] x [-h, h] first touches it at a vertex-edge
event (:func:`first_contact_angle`), with (L, phi) the polar coordinates of a top corner of the
cell, and rho, delta those of a rectangle corner from the TCP and the gripper axis:

    phi + acos(n / L)        the cell's top corner meets the bottom edge      n <= L <= |(n, h)|
    phi + asin(h / L)        the cell's top corner meets the side edge        |(n, h)| < L <= |(f, h)|
    delta + asin(r_z / rho)  a rectangle corner lands on the cell's top       (at x in [x_near, x_far])
    delta + acos(x_near/rho) a rectangle corner meets the cell's face         (below its top)

and alpha_min of the cell is the largest of those that occur (none: out of reach).  The paper's
closed form is the special case of one rectangle and a point: its third case is our side edge
(atan applied as asin(r / L)), its second our far corner against the face (atan(r / d_u) +
atan(sqrt(d_u^2 + r^2 - r_x^2) / r_x)), its first (d_u < r_x) "out of reach".  Its fourth,
phi + atan(r / d_l), treats the triangle between the TCP and the palm's corner as solid; we model
the fingers as what they are (else an object longer than the jaw face would block every grasp,
and a tilted finger's outer corner could dig into the floor unnoticed).  The tests check the
closed form against a brute-force rotation with a separating-axis overlap test, and walls beside
the grasp against hand-computed values.  alpha_min of a side is the largest over its cells and both
parts; the mirrored other side gives alpha_max = pi - (its alpha_min).  In lateral angles:

    b in [alpha_min(+y) - pi/2,  pi/2 - alpha_min(-y)]
    c in [alpha_min(-x) - pi/2,  pi/2 - alpha_min(+x)]

b = clip(beta) and c = clip(gamma) into these intervals and into +-``max_lateral_angle`` (paper:
about 0.5 rad).  The paper treats the two angles separately; then a wall along one axis also lies
in the other angle's footprint and blocks it, although leaning away by the first angle clears it.
So c is bounded first with the gripper upright, b next with the footprint shifted by that c (at a
cell of height r_z above the TCP the palm's centre line is displaced by r_z tan(c) along x), and c
last with the footprint shifted by the chosen b (by -r_z tan(b) along y).  The TCP height z_t for
the test is where the approach stops: the commanded z, or ``floor_clearance`` above the highest
cell under the finger pads when a finger lands on something first (step 5 of the primitive).
Unknown cells (NaN) impose no constraint; the planner paints the bin's outside as wall so the
walls always do.

Checks (rejection reasons, :class:`Rejection`)
---------------------------------------------
``too_little_depth`` (known fraction of the window below ``min_known_fraction``, or nothing known at
the centre), ``no_collision_free_b`` / ``no_collision_free_c`` (empty interval after clipping),
``outside_bin`` (a fingertip would leave the bin's inner footprint), ``out_of_reach`` (the TCP
would sit above ``max_tcp_height``), ``too_shallow`` (a finger lands on something so high that the
fingertips stop less than ``min_grasp_depth`` below the grasp point's surface: not in the paper, whose
network has to learn it; in simulated clutter it caused most failed grasps).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

import numpy as np

from .gripper import Gripper
from .ortho import OrthoImage
from .window import crop_window

try:  # numba is a core dependency (see binpick.ortho)
    import numba
except ImportError:  # pragma: no cover
    numba = None
from .workspace import Bin

__all__ = ["LateralConfig", "LateralController", "Adaptation", "Rejection", "ControllerMode", "first_contact_angle"]


_RIM_TOLERANCE = 0.005
"""Pad cells within this of the bin's wall height [m] count as rim, not as objects (depth check)."""
_FLOOR_TOLERANCE = 0.001
"""A pad landing within this of a tilted floor plane [m] lands on the floor (depth check)."""


class ControllerMode(str, enum.Enum):
    """How the lateral degrees of freedom are set (the planner's mode, not a fork of the code)."""

    SIX_DOF = "6dof"
    """b and c from the controller (the paper's method; with a planar-trained net: "Planar + Model")."""
    PLANAR = "planar"
    """b = c = 0: the paper's planar baseline.  Collisions are reported but not rejected unless
    ``LateralConfig.reject_planar_collisions``: the planar baseline learns about walls itself."""


class Rejection(str, enum.Enum):
    """Why a candidate was rejected (what a user debugging a cell needs to see)."""

    TOO_LITTLE_DEPTH = "too_little_depth"
    NO_COLLISION_FREE_B = "no_collision_free_b"
    NO_COLLISION_FREE_C = "no_collision_free_c"
    OUTSIDE_BIN = "outside_bin"
    OUT_OF_REACH = "out_of_reach"
    TOO_SHALLOW = "too_shallow"


@dataclass(frozen=True)
class LateralConfig:
    """Every constant of the controller C_bc (lengths in metres, angles in radians)."""

    gaussian_width_factor: float = 1.5
    """sigma of the weight w(y) for angle b, in finger widths (paper: 1.5)."""
    certainty: float = 0.5
    """rho: how far c leans towards the jaw-side surfaces versus the mean gradient (paper: 0.5)."""
    max_lateral_angle: float = 0.5
    """|b|, |c| are clipped to this (paper: about 0.5 rad)."""
    visible_slope: float = 1.05
    """Jaw-side slopes up to this angle (60 deg) count as fully visible faces."""
    step_slope: float = 1.35
    """Slopes steeper than this angle (77 deg) are depth steps: an undercut, or a face the camera
    cannot see.  With central differences over two cells, a step of h appears as atan(h / 2 cell):
    at 3.1 mm cells a 3 cm step measures 78 deg."""
    gradient_window: float = 0.10
    """Side of the square window s' for the gradients [m] (paper: 32 px, about 10-11 cm)."""
    c_strip_half_width: float = 0.02
    """Half width (along y) of the jaw strip whose rows are averaged for angle c [m]."""
    centre_radius: float = 0.004
    """Radius of the disc whose median height is the grasp point's surface [m]."""
    grasp_depth: float = 0.02
    """How far below that surface the fingertips go: z = surface - grasp_depth [m].  Deep enough
    that the jaws span the equator of small rounded objects (in simulation, TCPs at the centre
    height of single objects gave 42 of 80 oracle grasps, 6-12 mm lower 54 of 80)."""
    floor_clearance: float = 0.003
    """Lowest TCP height above the bin floor (the image plane, or ``Bin.floor_plane``) [m]."""
    min_grasp_depth: float = 0.01
    """Reject a grasp when a finger lands on something so high that the fingertips stop less than
    this far below the surface at the grasp point [m] (or less than half the commanded depth, when
    the floor limits it); 0 turns the check off.  Such jaws close over the object's top.  Chosen on
    development scenes (20 of 30, sim-6dof-v4, benchmarks/failure_modes.py): grasp rate 55 % with
    the check off, 68 % at 5 mm, 75 % at 10 mm, worse at 15 mm (the last objects get stuck).  Not
    in the paper; cards of models trained before it existed do not record it and plan with it."""
    max_tcp_height: float = 0.30
    """Highest TCP height above the image plane that the robot reaches [m]."""
    collision_margin: float = 0.003
    """Added to the palm and fingertip half widths in the collision model [m]."""
    min_known_fraction: float = 0.3
    """Reject when fewer window cells than this have a measured height."""
    coupling_inset: float = 0.05
    """How far inside its collision-free interval c is kept while b is bounded [rad]."""
    slope_statistic: str = "mean"
    """How the surface slopes behind beta and gamma_m are summarised: ``mean`` (the paper: the
    Gaussian-weighted mean across the jaws for b, the strip mean along them for c) or ``median``
    (unweighted medians: of the cells within 2 sigma of the jaw axis for b, of the strip for c): a plane gives its slope either way, but in clutter
    the median follows the surface most cells share instead of the steps between objects."""
    b_gain: float = 1.0
    """The desired b is ``b_gain`` * beta before it is clipped into its collision-free interval
    (1: the paper; 0: b only where collisions require it)."""
    c_gain: float = 1.0
    """The desired c is ``c_gain`` * gamma before it is clipped into its collision-free interval
    (1: the paper; 0: c only where collisions require it)."""
    reject_planar_collisions: bool = False
    """In planar mode, also reject candidates whose b = c = 0 lies outside the collision-free interval."""

    def __post_init__(self) -> None:
        if not 0 < self.visible_slope < self.step_slope <= math.pi / 2:
            raise ValueError("need 0 < visible_slope < step_slope <= pi/2")
        if not 0 < self.max_lateral_angle < math.pi / 2:
            raise ValueError("max_lateral_angle must lie in (0, pi/2)")
        for name in ("gaussian_width_factor", "gradient_window", "c_strip_half_width", "centre_radius"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be positive")
        if self.slope_statistic not in ("mean", "median"):
            raise ValueError("slope_statistic must be 'mean' or 'median'")
        if min(self.b_gain, self.c_gain) < 0:
            raise ValueError("b_gain and c_gain must not be negative")
        if min(self.certainty, self.grasp_depth, self.floor_clearance, self.collision_margin, self.min_grasp_depth) < 0:
            raise ValueError("certainty, grasp_depth, floor_clearance, collision_margin and min_grasp_depth "
                             "must not be negative")


@dataclass(frozen=True)
class Adaptation:
    """The controller's output for one candidate (all angles [rad], heights [m] above the plane).

    ``z`` is the commanded TCP height; ``stop_height`` >= z is where the approach will stop when a
    finger lands on something first (the collision model tests the gripper from there).  ``b`` and
    ``c`` are the pose's angles (Rz(a) Rx(b) Ry(c)); ``gamma``, ``gamma_*`` and ``c_interval`` are
    angles of the gripper axis in the section along the jaws, atan(tan c / cos b): equal to c when b = 0.

    ``accepted`` is False when ``rejection`` says why; the other fields are still filled where
    they could be computed (NaN otherwise), for debugging.
    """

    z: float
    b: float
    c: float
    beta: float
    gamma: float
    b_interval: tuple[float, float]
    c_interval: tuple[float, float]
    gamma_l: float
    gamma_r: float
    gamma_m: float
    surface_height: float
    known_fraction: float
    stop_height: float = float("nan")
    rejection: Rejection | None = None
    collision_free: bool = True

    @property
    def accepted(self) -> bool:
        return self.rejection is None


def _point_contact_py(r_x: float, r_z: float, near: float, far: float, half: float) -> float:
    """alpha at which the point (r_x, r_z) enters the tilting rectangle; -inf if it never does."""
    length = math.hypot(r_x, r_z)
    if length < near or length > math.hypot(far, half):
        return -math.inf
    phi = math.atan2(r_z, r_x)
    if length <= math.hypot(near, half):  # through the bottom edge
        return phi + math.acos(min(near / max(length, 1e-12), 1.0))
    return phi + math.asin(min(half / length, 1.0))  # through the side edge


def _contact_py(x_near: float, x_far: float, r_z: float, near: float, far: float, half: float) -> float:
    alpha = max(_point_contact(x_near, r_z, near, far, half), _point_contact(x_far, r_z, near, far, half))
    for along in (near, far):
        rho = math.hypot(along, half)
        delta = math.atan2(half, along)  # the corner's angle from the gripper axis
        if abs(r_z) <= rho:  # the corner meets the cell's top ...
            corner_x = math.sqrt(max(rho * rho - r_z * r_z, 0.0))
            if x_near <= corner_x <= x_far:
                alpha = max(alpha, delta + math.asin(max(min(r_z / rho, 1.0), -1.0)))
        if x_near < rho and math.sqrt(max(rho * rho - x_near * x_near, 0.0)) <= r_z:  # ... or its face
            alpha = max(alpha, delta + math.acos(min(x_near / rho, 1.0)))
    return alpha


def _contacts_py(x_near, x_far, r_z, near, far, half, out):
    for i in range(x_near.shape[0]):
        out[i] = _contact(x_near[i], x_far[i], r_z[i], near, far, half)


def _section_limits_py(patch, spacing, z, lean, pads, palm_axis_half, pad_centre, pad_half, finger_axis_half,
                       enclosed, finger_length, considered_height, finger_half, palm_half):
    """(alpha_min on the + side, on the - side) of one section; see LateralController._interval."""
    cells, columns = patch.shape
    axis_half = (cells - 1) // 2
    column_half = (columns - 1) // 2
    plus = -math.inf
    minus = -math.inf
    for j in range(columns):
        palm_top = -math.inf
        finger_top = -math.inf
        for i in range(cells):
            h = patch[i, j]
            if not (h == h):  # NaN: unknown, no constraint
                continue
            offset = abs((i - axis_half) * spacing - max(h - z, 0.0) * lean)
            if offset <= palm_axis_half and h > palm_top:
                palm_top = h
            in_finger = abs(offset - pad_centre) <= pad_half if pads else offset <= finger_axis_half
            if in_finger and h > finger_top:
                finger_top = h
        centre = (j - column_half) * spacing
        far_edge = abs(centre) + 0.5 * spacing
        alpha = -math.inf
        if finger_top > -math.inf and far_edge > enclosed:
            near_edge = max(abs(centre) - 0.5 * spacing, enclosed)
            alpha = _contact(near_edge, far_edge, finger_top - z, 0.0, finger_length, finger_half)
        if palm_top > -math.inf:
            near_edge = max(abs(centre) - 0.5 * spacing, 0.0)
            alpha = max(alpha, _contact(near_edge, far_edge, palm_top - z, finger_length, considered_height, palm_half))
        if centre >= 0.0 and alpha > plus:  # the centre column belongs to both sides
            plus = alpha
        if centre <= 0.0 and alpha > minus:
            minus = alpha
    return plus, minus


if numba is not None:
    _JIT = dict(cache=True, nogil=True, fastmath=False)
    _point_contact = numba.njit(**_JIT)(_point_contact_py)
    _contact = numba.njit(**_JIT)(_contact_py)
    _contacts = numba.njit(**_JIT)(_contacts_py)
    _section_limits = numba.njit(**_JIT)(_section_limits_py)
else:  # pragma: no cover
    _point_contact, _contact, _contacts, _section_limits = _point_contact_py, _contact_py, _contacts_py, _section_limits_py


def first_contact_angle(x_near, x_far, r_z, near: float, far: float, half: float) -> np.ndarray:
    """alpha_min (N,) [rad] of cells against one rectangle of the gripper outline.

    Parameters
    ----------
    x_near, x_far, r_z
        (N,) each: cell i is the column of material [x_near, x_far] x (-inf, r_z] in the section
        plane, x measured from the grasp axis on the side the gripper tilts towards, z from the
        TCP [m].  Requires 0 <= x_near <= x_far.
    near, far, half
        The rectangle [near, far] (along the grasp axis, from the TCP towards the palm) x
        [-half, half] (across) [m].

    Returns
    -------
    The largest angle between the gripper axis and the horizontal (on the cells' side) at which
    the rectangle, tilted towards the cell about the TCP, touches it: the gripper is clear of the
    cell for every larger angle.  -inf where it never touches.  Contacts are vertex-edge events:
    the cell's top corners against the rectangle's edges (bottom edge: phi + acos(near / L); side
    edge: phi + asin(half / L)), and the rectangle's outer corners (at distance rho and angle
    delta from the axis) against the cell's top (delta + asin(r_z / rho)) and its near face
    (delta + acos(x_near / rho)).
    """
    x_near, x_far, r_z = (np.ascontiguousarray(np.atleast_1d(v), dtype=np.float64) for v in (x_near, x_far, r_z))
    out = np.empty(x_near.shape[0])
    _contacts(x_near, x_far, r_z, float(near), float(far), float(half), out)
    return out


def _window_statistics_py(window, spacing, centre_radius, pad_inner, pad_outer, pad_half_y, sigma, strip_half,
                          span, rim):
    """One pass over the gradient window s' (rows along -y, columns along x; NaN unknown).

    Returns (known fraction, median height in the centre disc (NaN if none), highest height under
    the finger pads (-inf if none), the same over pad cells lower than ``rim`` (-inf if none),
    Gaussian-weighted mean d s/d y (NaN if none), max over x < 0 and min over x > 0 of the strip's
    row-averaged d s/d x (NaN if none), mean d s/d x over the strip (NaN if none)).  Gradients are
    central differences, NaN where a neighbour is unknown.
    """
    rows, cols = window.shape
    half_r = (rows - 1) // 2
    half_c = (cols - 1) // 2
    known = 0
    centre_values = np.empty(rows * cols)
    centre_count = 0
    pad_top = -np.inf
    pad_top_below_rim = -np.inf
    weighted = 0.0
    weights = 0.0
    strip_sum = 0.0
    strip_count = 0
    left_max = -np.inf
    right_min = np.inf
    for j in range(cols):
        xj = (j - half_c) * spacing
        column_sum = 0.0
        column_count = 0
        for i in range(rows):
            yi = -(i - half_r) * spacing
            h = window[i, j]
            if h == h:
                known += 1
                if math.hypot(xj, yi) <= centre_radius:
                    centre_values[centre_count] = h
                    centre_count += 1
                if pad_inner <= abs(xj) <= pad_outer and abs(yi) <= pad_half_y:
                    if h > pad_top:
                        pad_top = h
                    if h < rim and h > pad_top_below_rim:
                        pad_top_below_rim = h
            if 0 < i < rows - 1:
                gy = (window[i - 1, j] - window[i + 1, j]) / (2.0 * spacing)
                if gy == gy:
                    w = math.exp(-0.5 * (yi / sigma) ** 2)
                    weighted += w * gy
                    weights += w
            if 0 < j < cols - 1 and abs(yi) <= strip_half and abs(xj) <= span + 1e-12:
                gx = (window[i, j + 1] - window[i, j - 1]) / (2.0 * spacing)
                if gx == gx:
                    column_sum += gx
                    column_count += 1
        if column_count > 0:
            strip_sum += column_sum
            strip_count += column_count
            mean = column_sum / column_count
            if xj < 0 and mean > left_max:
                left_max = mean
            if xj > 0 and mean < right_min:
                right_min = mean
    surface = np.median(centre_values[:centre_count]) if centre_count > 0 else np.nan
    slope_y = weighted / weights if weights > 0 else np.nan
    return (known / (rows * cols), surface, pad_top, pad_top_below_rim, slope_y,
            left_max if left_max > -np.inf else np.nan, right_min if right_min < np.inf else np.nan,
            strip_sum / strip_count if strip_count > 0 else np.nan)


if numba is not None:
    _window_statistics = numba.njit(**_JIT)(_window_statistics_py)
else:  # pragma: no cover
    _window_statistics = _window_statistics_py


def _median_slopes(window: np.ndarray, spacing: float, across_half: float, strip_half: float,
                   span: float) -> tuple[float, float]:
    """(median d s/d y within ``across_half`` of the jaw axis, median d s/d x over the jaw strip
    |y| <= ``strip_half``, |x| <= ``span``) of the gradient window (rows along -y, NaN unknown),
    central differences [m/m]; NaN where no gradient is known."""
    rows, cols = window.shape
    x = (np.arange(cols) - (cols - 1) // 2) * spacing
    y = -(np.arange(rows) - (rows - 1) // 2) * spacing
    gy = (window[:-2, :] - window[2:, :]) / (2.0 * spacing)  # rows 1 .. rows-2
    gy = gy[np.abs(y[1:-1]) <= across_half]
    gx = (window[:, 2:] - window[:, :-2]) / (2.0 * spacing)  # columns 1 .. cols-2
    gx = gx[np.abs(y) <= strip_half][:, np.abs(x[1:-1]) <= span + 1e-12]
    return tuple(float(np.nanmedian(g)) if np.isfinite(g).any() else float("nan") for g in (gy, gx))


def _rectangle_corners(x, y, a, along: float, across: float) -> tuple[np.ndarray, np.ndarray]:
    """Plane coordinates of the corners (+-along, +-across) [m], in the grasp frame (jaw axis at
    angle a [rad]), of rectangles centred on grasps (x, y) [m]: x and y arrays (4, *shape), where
    ``shape`` is that of x, y, a broadcast together."""
    x, y, a = np.broadcast_arrays(np.asarray(x, float), np.asarray(y, float), np.asarray(a, float))
    signs = (4,) + (1,) * x.ndim
    u = np.array([along, along, -along, -along]).reshape(signs)
    v = np.array([across, -across, across, -across]).reshape(signs)
    ca, sa = np.cos(a), np.sin(a)
    return x + ca * u - sa * v, y + sa * u + ca * v


@dataclass
class LateralController:
    """C_bc for one gripper (see the module docstring).  Cheap to build; reuse it across frames."""

    gripper: Gripper = field(default_factory=Gripper)
    config: LateralConfig = field(default_factory=LateralConfig)

    def _sizes(self, pixels_per_metre: float) -> dict:
        """Window sizes [px] (odd, so that the grasp point is a pixel centre) at a resolution."""
        def odd(length: float) -> int:
            return 2 * int(math.ceil(0.5 * length * pixels_per_metre)) + 1

        g = self.gripper
        reach = math.hypot(g.considered_height, max(g.palm_half_length, g.palm_half_depth) + self.config.collision_margin)
        span = 2.0 * (0.5 * g.primitive_widths[-1] + g.finger_thickness)
        # The other angle's tilt shifts the footprint along the rotation axis by up to this much.
        lean = g.considered_height * math.tan(self.config.max_lateral_angle)
        return {
            "gradient": odd(max(self.config.gradient_window, span + 2.0 / pixels_per_metre)),
            "reach": odd(2.0 * reach),
            "along": odd(2.0 * (g.palm_half_length + self.config.collision_margin + lean)),
            "across": odd(2.0 * (g.palm_half_depth + self.config.collision_margin + lean)),
        }

    def adapt(
        self,
        image: OrthoImage,
        x: float,
        y: float,
        a: float,
        primitive: int,
        mode: ControllerMode | str = ControllerMode.SIX_DOF,
        bin: Bin | None = None,
        check_depth: bool = True,
    ) -> Adaptation:
        """z, b, c for the planar grasp (x, y, a) [m, m, rad] in the image's plane frame.

        ``bin`` (optional) enables the ``outside_bin`` check; ``check_depth=False`` skips the
        ``too_shallow`` check (which otherwise comes first and returns before b and c are
        computed: it is cheap, the collision intervals are not).  Never raises for bad depth: a
        window that cannot be adapted comes back with ``rejection`` set.
        """
        mode = ControllerMode(mode)
        cfg = self.config
        gripper = self.gripper
        width = gripper.width(primitive)
        p = image.spec.pixels_per_metre
        spacing = 1.0 / p
        sizes = self._sizes(p)

        window = crop_window(image.height, image.spec, x, y, a, sizes["gradient"]).astype(np.float64)
        window[~np.isfinite(window)] = np.nan  # +-inf from a bad sensor is as unknown as NaN
        pad_inner = 0.5 * width
        # The planner paints the bin's outside as rim (wall height); a finger beside a wall can
        # overlap that paint by a cell without touching the wall.  Walls are the collision model's
        # business, so the depth check below looks only at what is lower than the rim.
        rim = bin.wall_height - _RIM_TOLERANCE if bin is not None and bin.wall_height > 0 else math.inf
        known_fraction, surface, pad_top, pad_top_below_rim, slope_y, left_max, right_min, slope_x = _window_statistics(
            window, spacing, max(cfg.centre_radius, spacing), pad_inner, pad_inner + gripper.finger_thickness,
            0.5 * gripper.finger_width, cfg.gaussian_width_factor * gripper.finger_width, cfg.c_strip_half_width,
            pad_inner + gripper.finger_thickness, rim)
        nan = float("nan")
        if known_fraction < cfg.min_known_fraction or not math.isfinite(surface):
            return Adaptation(nan, 0.0, 0.0, nan, nan, (nan, nan), (nan, nan), nan, nan, nan, surface_height=nan,
                              known_fraction=known_fraction, rejection=Rejection.TOO_LITTLE_DEPTH)
        floor = float(bin.floor_height(x, y)) if bin is not None else 0.0  # 0 unless the plane is tilted
        z = max(surface - cfg.grasp_depth, floor + cfg.floor_clearance)
        # Where the approach stops if a finger lands on something first (step 5 of the primitive):
        # just above the highest known cell under the two finger pads.  Collisions are tested from there.
        test_height = max(z, pad_top + cfg.floor_clearance)
        # A finger landing on something about as high as the grasp point leaves the jaws closing
        # over the object's top (or on a face too wide to grasp).  In simulated clutter
        # (sim-6dof-v4, 20-of-30 development scenes, benchmarks/failure_modes.py) most failed grasps
        # were of this kind.  Only a raised stop counts: a flat object that the floor keeps shallow
        # is not rejected.
        landing = pad_top_below_rim + cfg.floor_clearance
        raised = landing > z
        if raised and bin is not None and (bin.floor_plane[1] or bin.floor_plane[2]):
            # A floor tilted against the image plane rises under one pad: landing on it is not raised.
            corners = _rectangle_corners(x, y, a, pad_inner + gripper.finger_thickness, gripper.finger_width)
            pad_floor = float(np.max(bin.floor_height(*corners)))
            raised = landing > pad_floor + cfg.floor_clearance + _FLOOR_TOLERANCE
        if (check_depth and cfg.min_grasp_depth > 0 and raised
                and surface - landing < min(cfg.min_grasp_depth, 0.5 * (surface - z))):
            return Adaptation(z, 0.0, 0.0, nan, nan, (nan, nan), (nan, nan), nan, nan, nan, surface_height=surface,
                              known_fraction=known_fraction, stop_height=test_height, rejection=Rejection.TOO_SHALLOW,
                              collision_free=False)
        if cfg.slope_statistic == "median":
            slope_y, slope_x = _median_slopes(window, spacing, 2.0 * cfg.gaussian_width_factor * gripper.finger_width,
                                              cfg.c_strip_half_width, pad_inner + gripper.finger_thickness)
        # --- beta: the slope across the jaws (Gaussian-weighted mean, or the median above).
        beta = math.atan(slope_y) if math.isfinite(slope_y) else 0.0

        # --- gamma: jaw-side surfaces and the mean slope along the jaws.
        gamma_m = -math.atan(slope_x) if math.isfinite(slope_x) else 0.0
        omega_l = math.atan(left_max) if math.isfinite(left_max) else math.pi / 2
        omega_r = math.atan(right_min) if math.isfinite(right_min) else -math.pi / 2
        gamma_l, gamma_r = -omega_l, -omega_r
        v_l, v_r = (min(max((cfg.step_slope - abs(w)) / (cfg.step_slope - cfg.visible_slope), 0.0), 1.0) for w in (omega_l, omega_r))
        visible = max(v_l, v_r)
        gamma_side = (v_l * gamma_l + v_r * gamma_r) / (v_l + v_r) if visible > 0 else 0.0
        gamma = (gamma_m + cfg.certainty * visible * gamma_side) / (1.0 + cfg.certainty * visible)
        wanted_b, wanted_c = cfg.b_gain * beta, cfg.c_gain * gamma

        # --- collision-free intervals from the maximum profiles.  The paper treats b and c
        # separately; a wall along one axis then blocks the other angle's section too.  So c is
        # bounded first (gripper upright across the jaws), then b with the gripper tilted by that
        # c, then c again with the gripper tilted by that b.
        limit = cfg.max_lateral_angle
        patch_b = self._section_patch(image, x, y, a, sizes["along"], sizes["reach"], across_jaws=True)
        patch_c = self._section_patch(image, x, y, a, sizes["across"], sizes["reach"], across_jaws=False)
        c_lo, c_hi = self._interval(patch_c, spacing, test_height, primitive, 0.0, across_jaws=False)
        if mode is ControllerMode.PLANAR:  # the planar gripper stays upright: no coupling to compute
            b_lo, b_hi = self._interval(patch_b, spacing, test_height, primitive, 0.0, across_jaws=True)
            b_interval, c_interval = self._clipped((b_lo, b_hi), limit), self._clipped((c_lo, c_hi), limit)
        else:
            c_interval = self._clipped((c_lo, c_hi), limit)
            # For the b pass, c stays a little inside its interval: at the interval's edge the palm
            # just touches the obstacle in the c section, and the b section's footprint model (a
            # shift by r_z tan c) is slightly more conservative, so it would still see the touch.
            inset = min(cfg.coupling_inset, 0.5 * (c_interval[1] - c_interval[0]))
            c_first = float(np.clip(wanted_c, c_interval[0] + inset, c_interval[1] - inset)) if inset >= 0 else 0.0
            b_interval = self._clipped(self._interval(patch_b, spacing, test_height, primitive, c_first, True), limit)
            b_chosen = float(np.clip(wanted_b, *b_interval)) if b_interval[0] <= b_interval[1] else 0.0
            c_interval = self._clipped(self._interval(patch_c, spacing, test_height, primitive, b_chosen, False), limit)

        fields = dict(beta=beta, gamma=gamma, b_interval=b_interval, c_interval=c_interval, gamma_l=gamma_l,
                      gamma_r=gamma_r, gamma_m=gamma_m, surface_height=surface, known_fraction=known_fraction,
                      stop_height=test_height)
        rejection = None
        if mode is ControllerMode.SIX_DOF:
            if b_interval[0] > b_interval[1]:
                rejection = Rejection.NO_COLLISION_FREE_B
            elif c_interval[0] > c_interval[1]:
                rejection = Rejection.NO_COLLISION_FREE_C
            b = float(np.clip(wanted_b, *b_interval)) if rejection is None else 0.0
            c_section = float(np.clip(wanted_c, *c_interval)) if rejection is None else 0.0
            c = math.atan(math.tan(c_section) * math.cos(b))  # the Euler angle giving that section angle
            collision_free = rejection is None
        else:
            b = c = 0.0
            collision_free = b_lo <= 0.0 <= b_hi and c_lo <= 0.0 <= c_hi
            if cfg.reject_planar_collisions and not collision_free:
                rejection = Rejection.NO_COLLISION_FREE_B if not b_lo <= 0.0 <= b_hi else Rejection.NO_COLLISION_FREE_C
        if rejection is None and z > cfg.max_tcp_height:
            rejection = Rejection.OUT_OF_REACH
        if rejection is None and bin is not None and not self.fingers_inside_bin(image.spec, bin, x, y, a, width):
            rejection = Rejection.OUTSIDE_BIN
        return Adaptation(z, b, c, rejection=rejection, collision_free=collision_free, **fields)

    @staticmethod
    def _clipped(interval: tuple[float, float], limit: float) -> tuple[float, float]:
        return (max(interval[0], -limit), min(interval[1], limit))

    def _section_patch(self, image: OrthoImage, x: float, y: float, a: float, axis_cells: int, section_cells: int,
                       across_jaws: bool) -> np.ndarray:
        """Heights (axis_cells, section_cells) [m] around the grasp in section coordinates.

        Axis 0 runs along the rotation axis (x_grasp for b, y_grasp for c), axis 1 across it in the
        section plane, growing towards the side that a positive coordinate names (+y for b, +x for c).
        """
        if across_jaws:
            patch = crop_window(image.height, image.spec, x, y, a, (section_cells, axis_cells))[::-1].T
        else:  # rows run along -y in a window: flip them so that axis 0 grows with +y
            patch = crop_window(image.height, image.spec, x, y, a, (axis_cells, section_cells))[::-1]
        return np.where(np.isfinite(patch), patch, np.nan)

    def _interval(self, patch: np.ndarray, spacing: float, z: float, primitive: int, other_tilt: float,
                  across_jaws: bool) -> tuple[float, float]:
        """[lo, hi] of b (``across_jaws``) or c allowed by the collision model.

        ``patch`` comes from :meth:`_section_patch` with cells ``spacing`` [m] apart; ``z`` is the
        TCP height from which the gripper is tested; ``other_tilt`` is the other lateral angle
        [rad] already chosen: the gripper's footprint on the rotation axis is shifted by (height
        above the TCP) * tan(tilt) at each cell's height (c > 0 leans the palm towards +x, b > 0
        towards -y).
        """
        g = self.gripper
        margin = self.config.collision_margin
        section = g.section_b() if across_jaws else g.section_c(primitive)
        # The footprint on the rotation axis: for b (axis x) the palm's length and the two finger
        # pads at d_m / 2 .. + thickness; for c (axis y) the palm's depth and the jaw faces' width.
        if across_jaws:
            palm_axis_half = g.palm_half_length + margin
            pad_centre = 0.5 * g.width(primitive) + 0.5 * g.finger_thickness
        else:
            palm_axis_half = g.palm_half_depth + margin
            pad_centre = 0.0
        lean = math.tan(other_tilt) * (1.0 if across_jaws else -1.0)
        alpha_plus, alpha_minus = _section_limits(
            np.ascontiguousarray(patch, dtype=np.float64), spacing, z, lean, across_jaws, palm_axis_half, pad_centre,
            0.5 * g.finger_thickness + 0.5 * spacing, 0.5 * g.finger_width + 0.5 * spacing,
            section.enclosed_half_width, section.finger_length, section.considered_height,
            section.finger_half_width + margin, section.palm_half_width + margin,
        )
        if across_jaws:  # b leans the palm towards -y: +y obstacles bound b from below
            return alpha_plus - math.pi / 2, math.pi / 2 - alpha_minus
        return alpha_minus - math.pi / 2, math.pi / 2 - alpha_plus  # c leans towards +x

    def fingers_inside_bin(self, spec, bin: Bin, x, y, a, width: float) -> np.ndarray:
        """Whether both fingertips of grasps (x, y, a) [m, m, rad] in ``spec``'s plane frame, at
        opening ``width`` [m], lie inside the bin's inner footprint (the ``outside_bin`` check).

        ``x``, ``y``, ``a``: arrays of one shape (or scalars); returns a bool array of that shape.
        Vectorised so that the planner can mask a whole grid of candidates at once.
        """
        xs, ys = _rectangle_corners(x, y, a, 0.5 * width + self.gripper.finger_thickness, 0.5 * self.gripper.finger_width)
        corners = np.stack([xs, ys, np.zeros_like(xs)], -1)
        return bin.contains(spec.plane_to_world(corners.reshape(-1, 3))).reshape(xs.shape).all(axis=0)

