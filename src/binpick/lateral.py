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

    tan b = s_y,    tan c = -s_x.

The paper's printed formulas carry a minus sign on both and integrate along the other image axes;
that is its image convention (jaws along the printed y), not a different method.  Here the jaws
lie along x as in the paper's Fig. 2b, and the tests pin the signs on tilted planes.

Height z (paper: "calculated trivially based on the center distance")
--------------------------------------------------------------------
z = median of the known heights within ``centre_radius`` of the grasp point, minus
``grasp_depth`` (the fingertips go that far below the surface they straddle), and never below
``floor_clearance`` above the image plane.  The median ignores missing pixels and single outliers.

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

Collision-free interval [alpha_min, alpha_max] (paper Fig. 3a)
---------------------------------------------------------------
In each section (across the jaws for b, along them for c) the gripper is the union of two
rectangles in (along, across) coordinates from the TCP (:class:`binpick.gripper.SectionModel`):
the fingers [0, d_l] x [e, w] and the palm [d_l, d_u] x [-r, r] (paper: a rectangle of sides
d_u - d_l and 2r; e is the half width of what the jaws enclose).  Each part meets its own maximum
profile along the rotation axis, over its own extent along that axis (paper: s_b = max_x s,
s_c = max_y s): for b, the finger pads' x range and the palm's; for c, the finger width and the
palm depth.  Each profile cell i is a column of material whose near edge lies at r_x from the
grasp axis and whose top is r_z = h_i - z_t above the TCP.  Tilting the gripper towards a column
(alpha = angle between the gripper axis and the horizontal on the column's side; pi/2 = planar)
first touches it, for a rectangle [n, f] x [., h] with corners at |A| = sqrt(n^2 + h^2) and
|B| = sqrt(f^2 + h^2), and (L, phi) the polar coordinates of the column top, at

    alpha_min = phi + acos(n / L)              n <= L <= |A|   (the bottom edge meets the top)
              = phi + asin(h / L)              |A| < L <= |B|  (the side edge meets the top)
              = atan(h / f) + acos(r_x / |B|)  L > |B|, r_z > 0, r_x < |B|  (corner B meets the face)
              = no constraint                  otherwise (L < n passes under, or out of reach).

These are the paper's cases: its third is our side edge (asin(r / L)), its second our corner
(atan(r / d_u) + atan(sqrt(d_u^2 + r^2 - r_x^2) / r_x)), its first (d_u < r_x) our "out of
reach" with the exact reach |B|.  Its fourth, phi + atan(r / d_l), treats the triangle between the
TCP and the palm corner as solid; we model the fingers as what they are instead (else an object
longer than the jaw face would block every grasp, and a tilted finger's outer corner could dig into
the floor unnoticed).  The closed form is checked against a brute-force rotation in the tests.
alpha_min of a side is the largest value over its columns and both parts; the other side,
mirrored, gives alpha_max = pi - (its alpha_min).  In terms of the lateral angles:

    b in [alpha_min(+y) - pi/2,  pi/2 - alpha_min(-y)]
    c in [alpha_min(-x) - pi/2,  pi/2 - alpha_min(+x)]

Finally b = clip(beta), c = clip(gamma) into those intervals and into +-``max_lateral_angle``
(paper: about 0.5 rad).  The TCP height z_t for this test is where the approach stops: the
commanded z, or ``floor_clearance`` above the highest cell under the finger pads when a finger lands
on something first (step 5 of the primitive).  Unknown cells (NaN) impose no constraint; the
planner paints the bin's outside as wall so the walls always do.  The two angles are treated
separately, as in the paper.

Checks (rejection reasons, :class:`Rejection`)
---------------------------------------------
``too_little_depth`` (known fraction of the window below ``min_known_fraction``, or nothing known at
the centre), ``no_collision_free_b`` / ``no_collision_free_c`` (empty interval after clipping),
``outside_bin`` (a fingertip would leave the bin's inner footprint), ``out_of_reach`` (the TCP
would sit above ``max_tcp_height``).
"""

from __future__ import annotations

import enum
import math
import warnings
from dataclasses import dataclass, field

import numpy as np

from .gripper import Gripper, SectionModel
from .ortho import OrthoImage
from .window import crop_window
from .workspace import Bin

__all__ = ["LateralConfig", "LateralController", "Adaptation", "Rejection", "ControllerMode", "first_contact_angle"]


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


@dataclass(frozen=True)
class LateralConfig:
    """Every constant of the controller C_bc (lengths in metres, angles in radians)."""

    gaussian_width_factor: float = 1.5
    """sigma of the weight w(y) for angle b, in finger widths (paper: 1.5)."""
    certainty: float = 0.5
    """rho: how far c leans towards the jaw-side surfaces versus the mean gradient (paper: 0.5)."""
    max_lateral_angle: float = 0.5
    """|b|, |c| are clipped to this (paper: about 0.5 rad)."""
    visible_slope: float = 1.2
    """Jaw-side slopes up to atan(...) = this angle count as fully visible faces."""
    step_slope: float = 1.45
    """Slopes steeper than this angle are depth steps: an undercut or a face the camera cannot see."""
    gradient_window: float = 0.10
    """Side of the square window s' for the gradients [m] (paper: 32 px, about 10-11 cm)."""
    c_strip_half_width: float = 0.02
    """Half width (along y) of the jaw strip whose rows are averaged for angle c [m]."""
    centre_radius: float = 0.004
    """Radius of the disc whose median height is the grasp point's surface [m]."""
    grasp_depth: float = 0.015
    """How far below that surface the fingertips go: z = surface - grasp_depth [m]."""
    floor_clearance: float = 0.003
    """Lowest TCP height above the image plane (the bin floor) [m]."""
    max_tcp_height: float = 0.30
    """Highest TCP height above the image plane that the robot reaches [m]."""
    collision_margin: float = 0.003
    """Added to the palm and fingertip half widths in the collision model [m]."""
    min_known_fraction: float = 0.3
    """Reject when fewer window cells than this have a measured height."""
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
        if self.certainty < 0 or self.grasp_depth < 0 or self.floor_clearance < 0 or self.collision_margin < 0:
            raise ValueError("certainty, grasp_depth, floor_clearance and collision_margin must not be negative")


@dataclass(frozen=True)
class Adaptation:
    """The controller's output for one candidate (all angles [rad], heights [m] above the plane).

    ``z`` is the commanded TCP height; ``stop_height`` >= z is where the approach will stop when a
    finger lands on something first (the collision model tests the gripper from there).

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


def _point_contact(r_x: np.ndarray, r_z: np.ndarray, near: float, far: float, half: float) -> np.ndarray:
    """alpha at which the point (r_x, r_z) enters the tilting rectangle; -inf if it never does."""
    length = np.hypot(r_x, r_z)
    phi = np.arctan2(r_z, r_x)
    safe = np.maximum(length, 1e-12)
    psi = np.where(length <= math.hypot(near, half), np.arccos(np.clip(near / safe, -1.0, 1.0)),
                   np.arcsin(np.clip(half / safe, -1.0, 1.0)))
    return np.where((length >= near) & (length <= math.hypot(far, half)), phi + psi, -np.inf)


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
    edge: phi + asin(half / L)), the rectangle's outer corners against the cell's top (delta +
    asin(r_z / rho)) and its far corner against the cell's face (delta + acos(x_near / rho)).
    """
    x_near = np.asarray(x_near, dtype=float)
    x_far = np.asarray(x_far, dtype=float)
    r_z = np.asarray(r_z, dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        alpha = np.maximum(_point_contact(x_near, r_z, near, far, half), _point_contact(x_far, r_z, near, far, half))
        for along in (near, far):
            rho = math.hypot(along, half)
            delta = math.atan2(half, along)  # the corner's angle from the gripper axis
            reaches = np.abs(r_z) <= rho
            corner_x = np.sqrt(np.maximum(rho * rho - r_z * r_z, 0.0))
            on_top = reaches & (corner_x >= x_near) & (corner_x <= x_far)
            alpha = np.where(on_top, np.maximum(alpha, delta + np.arcsin(np.clip(r_z / rho, -1.0, 1.0))), alpha)
        rho = math.hypot(far, half)
        face_height = np.sqrt(np.maximum(rho * rho - x_near * x_near, 0.0))
        on_face = (x_near < rho) & (face_height <= r_z)
        face = math.atan2(half, far) + np.arccos(np.clip(x_near / rho, -1.0, 1.0))
        alpha = np.where(on_face, np.maximum(alpha, face), alpha)
    return alpha


def _central_gradients(window: np.ndarray, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """(d s / d x, d s / d y) of a grasp-frame window (rows along -y), NaN where a neighbour is unknown."""
    gx = np.full(window.shape, np.nan, dtype=np.float64)
    gy = np.full(window.shape, np.nan, dtype=np.float64)
    gx[:, 1:-1] = (window[:, 2:] - window[:, :-2]) / (2.0 * spacing)
    gy[1:-1, :] = (window[:-2, :] - window[2:, :]) / (2.0 * spacing)  # row 0 is the +y edge
    return gx, gy


def _side_limit(alpha: np.ndarray) -> float:
    """The binding alpha_min of one side (-inf when nothing constrains it)."""
    finite = alpha[np.isfinite(alpha)]
    return float(finite.max()) if finite.size else -math.inf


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
        return {
            "gradient": odd(max(self.config.gradient_window, span + 2.0 / pixels_per_metre)),
            "reach": odd(2.0 * reach),
            "along": odd(2.0 * (g.palm_half_length + self.config.collision_margin)),
            "across": odd(2.0 * (g.palm_half_depth + self.config.collision_margin)),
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
    ) -> Adaptation:
        """z, b, c for the planar grasp (x, y, a) [m, m, rad] in the image's plane frame.

        ``bin`` (optional) enables the ``outside_bin`` check.  Never raises for bad depth: a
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
        known_fraction = float(np.isfinite(window).mean())
        half = (sizes["gradient"] - 1) // 2
        offsets = (np.arange(sizes["gradient"]) - half) * spacing  # grasp-frame x of columns, -y of rows
        xs = offsets[None, :]
        ys = -offsets[:, None]

        centre = window[np.hypot(xs, ys) <= max(cfg.centre_radius, spacing)]
        centre = centre[np.isfinite(centre)]
        nan = float("nan")
        empty = dict(b_interval=(nan, nan), c_interval=(nan, nan), gamma_l=nan, gamma_r=nan, gamma_m=nan)
        if known_fraction < cfg.min_known_fraction or centre.size == 0:
            return Adaptation(nan, 0.0, 0.0, nan, nan, surface_height=nan, known_fraction=known_fraction,
                              rejection=Rejection.TOO_LITTLE_DEPTH, **empty)
        surface = float(np.median(centre))
        z = max(surface - cfg.grasp_depth, cfg.floor_clearance)
        # Where the approach stops if a finger lands on something first (step 5 of the primitive):
        # just above the highest known cell under the two finger pads.  Collisions are tested from there.
        pads = (np.abs(np.abs(xs) - 0.5 * width - 0.5 * gripper.finger_thickness) <= 0.5 * gripper.finger_thickness) \
            & (np.abs(ys) <= 0.5 * gripper.finger_width)
        pad_heights = window[pads & np.isfinite(window)]
        test_height = z
        if pad_heights.size and pad_heights.max() + cfg.floor_clearance > z:
            test_height = float(pad_heights.max()) + cfg.floor_clearance

        # --- beta: Gaussian-weighted mean slope across the jaws.
        gx, gy = _central_gradients(window, spacing)
        sigma = cfg.gaussian_width_factor * gripper.finger_width
        weight = np.broadcast_to(np.exp(-0.5 * (ys / sigma) ** 2), gy.shape)
        valid = np.isfinite(gy)
        beta = math.atan(float((weight * np.where(valid, gy, 0.0)).sum() / max(weight[valid].sum(), 1e-12))) if valid.any() else 0.0

        # --- gamma: jaw-side surfaces and the mean slope along the jaws.
        span = 0.5 * width + gripper.finger_thickness
        strip_rows = np.abs(ys[:, 0]) <= cfg.c_strip_half_width
        in_span = np.abs(xs[0]) <= span + 1e-12
        strip = gx[strip_rows][:, in_span]
        with np.errstate(invalid="ignore"):
            profile = np.nanmean(np.where(np.isfinite(strip), strip, np.nan), axis=0) if strip.size else np.array([])
        x_span = xs[0][in_span]
        left, right = profile[(x_span < 0) & np.isfinite(profile)], profile[(x_span > 0) & np.isfinite(profile)]
        finite_strip = strip[np.isfinite(strip)]
        gamma_m = -math.atan(float(finite_strip.mean())) if finite_strip.size else 0.0
        omega_l = math.atan(float(left.max())) if left.size else math.pi / 2
        omega_r = math.atan(float(right.min())) if right.size else -math.pi / 2
        gamma_l, gamma_r = -omega_l, -omega_r
        v_l, v_r = (min(max((cfg.step_slope - abs(w)) / (cfg.step_slope - cfg.visible_slope), 0.0), 1.0) for w in (omega_l, omega_r))
        visible = max(v_l, v_r)
        gamma_side = (v_l * gamma_l + v_r * gamma_r) / (v_l + v_r) if visible > 0 else 0.0
        gamma = (gamma_m + cfg.certainty * visible * gamma_side) / (1.0 + cfg.certainty * visible)

        # --- collision-free intervals from the maximum profiles.
        section_b = gripper.section_b()
        section_c = gripper.section_c(primitive)
        along = (np.arange(sizes["along"]) - (sizes["along"] - 1) // 2) * spacing  # patch cells on the rotation axis
        across = (np.arange(sizes["across"]) - (sizes["across"] - 1) // 2) * spacing
        pad_cells = np.abs(np.abs(along) - 0.5 * width - 0.5 * gripper.finger_thickness) <= 0.5 * gripper.finger_thickness + 0.5 * spacing
        b_lo, b_hi = self._interval(image, x, y, a, test_height, section_b, pad_cells,
                                    sizes["reach"], sizes["along"], across_jaws=True)
        c_lo, c_hi = self._interval(image, x, y, a, test_height, section_c,
                                    np.abs(across) <= 0.5 * gripper.finger_width + 0.5 * spacing,
                                    sizes["across"], sizes["reach"], across_jaws=False)
        limit = cfg.max_lateral_angle
        b_interval = (max(b_lo, -limit), min(b_hi, limit))
        c_interval = (max(c_lo, -limit), min(c_hi, limit))

        fields = dict(beta=beta, gamma=gamma, b_interval=b_interval, c_interval=c_interval, gamma_l=gamma_l,
                      gamma_r=gamma_r, gamma_m=gamma_m, surface_height=surface, known_fraction=known_fraction,
                      stop_height=test_height)
        rejection = None
        if mode is ControllerMode.SIX_DOF:
            if b_interval[0] > b_interval[1]:
                rejection = Rejection.NO_COLLISION_FREE_B
            elif c_interval[0] > c_interval[1]:
                rejection = Rejection.NO_COLLISION_FREE_C
            b = float(np.clip(beta, *b_interval)) if rejection is None else 0.0
            c = float(np.clip(gamma, *c_interval)) if rejection is None else 0.0
            collision_free = rejection is None
        else:
            b = c = 0.0
            collision_free = b_lo <= 0.0 <= b_hi and c_lo <= 0.0 <= c_hi
            if cfg.reject_planar_collisions and not collision_free:
                rejection = Rejection.NO_COLLISION_FREE_B if not b_lo <= 0.0 <= b_hi else Rejection.NO_COLLISION_FREE_C
        if rejection is None and z > cfg.max_tcp_height:
            rejection = Rejection.OUT_OF_REACH
        if rejection is None and bin is not None and not self._inside_bin(image, bin, x, y, a, width):
            rejection = Rejection.OUTSIDE_BIN
        return Adaptation(z, b, c, rejection=rejection, collision_free=collision_free, **fields)

    def _side_limits(self, profile: np.ndarray, spacing: float, z: float, inner: float,
                     near: float, far: float, half: float) -> tuple[float, float]:
        """alpha_min on the + and - side of one rectangle against one profile (index 0 = most negative)."""
        centre = (np.arange(profile.size) - (profile.size - 1) // 2) * spacing
        # Each sample is a cell `spacing` wide.  Cells reaching past the enclosed region count, from
        # its edge on; the centre cell is split between the two sides.
        near_edge = np.maximum(np.abs(centre) - 0.5 * spacing, inner)
        far_edge = np.abs(centre) + 0.5 * spacing
        considered = (far_edge > inner) & np.isfinite(profile)
        limits = []
        for side in (centre >= 0, centre <= 0):
            chosen = considered & side
            limits.append(_side_limit(first_contact_angle(near_edge[chosen], far_edge[chosen], profile[chosen] - z,
                                                          near, far, half)))
        return limits[0], limits[1]

    def _interval(self, image: OrthoImage, x: float, y: float, a: float, z: float, section: SectionModel,
                  finger_rows: np.ndarray, rows: int, cols: int, across_jaws: bool) -> tuple[float, float]:
        """[lo, hi] of b (``across_jaws``) or c allowed by the collision model of ``section``.

        ``z`` is the TCP height from which the gripper is tested.  The patch spans the palm along
        the rotation axis and the reach across it; ``finger_rows`` (bool over the patch's
        rotation-axis cells) selects where the fingers are.
        """
        patch = crop_window(image.height, image.spec, x, y, a, (rows, cols))
        if across_jaws:  # rotation axis = window columns (x); profile along y, reversed to grow with +y
            patch = patch[::-1].T
        spacing = 1.0 / image.spec.pixels_per_metre
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # all-unknown columns: NaN, no constraint
            palm_profile = np.nanmax(patch, axis=0)
            finger_profile = np.nanmax(patch[finger_rows], axis=0)
        margin = self.config.collision_margin
        fingers = self._side_limits(finger_profile, spacing, z, section.enclosed_half_width,
                                    0.0, section.finger_length, section.finger_half_width + margin)
        palm = self._side_limits(palm_profile, spacing, z, 0.0,
                                 section.finger_length, section.considered_height, section.palm_half_width + margin)
        alpha_plus, alpha_minus = max(fingers[0], palm[0]), max(fingers[1], palm[1])
        if across_jaws:  # b leans the palm towards -y: +y obstacles bound b from below
            return alpha_plus - math.pi / 2, math.pi / 2 - alpha_minus
        return alpha_minus - math.pi / 2, math.pi / 2 - alpha_plus  # c leans towards +x

    def _inside_bin(self, image: OrthoImage, bin: Bin, x: float, y: float, a: float, width: float) -> bool:
        reach = 0.5 * width + self.gripper.finger_thickness
        half_w = 0.5 * self.gripper.finger_width
        ca, sa = math.cos(a), math.sin(a)
        corners = []
        for along in (-reach, reach):
            for across in (-half_w, half_w):
                corners.append((x + ca * along - sa * across, y + sa * along + ca * across, 0.0))
        return bool(bin.contains(image.spec.plane_to_world(np.array(corners))).all())
