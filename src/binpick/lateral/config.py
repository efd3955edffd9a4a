"""What the controller C_bc is set by and what it returns: modes, rejection reasons, constants, results.

Lengths are in metres, angles in radians; the derivation behind each constant is in
``docs/controller.md``.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

from ..errors import ConfigError

__all__ = [
    "ControllerMode",
    "Rejection",
    "LateralConfig",
    "Adaptation",
    "LateralVariant",
    "LEARNED_VARIANTS",
    "LATERAL_POLICIES",
]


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
    WALL_COLLISION = "wall_collision"
    NOTHING_HELD = "nothing_held"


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
    that the jaws span the equator of small rounded objects (docs/experiments.md: grasp depth)."""
    floor_clearance: float = 0.003
    """Lowest TCP height above the bin floor (the image plane, or ``Bin.floor_plane``) [m]."""
    min_grasp_depth: float = 0.01
    """Reject a grasp when a finger lands on something so high that the fingertips stop less than
    this far below the surface at the grasp point [m] (or less than half the commanded depth, when
    the floor limits it); 0 turns the check off.  Such jaws close over the object's top.  Not in
    the paper (how the 10 mm were chosen: docs/experiments.md); cards of models trained before it
    existed do not record it and plan with it."""
    min_held_height: float = 0.008
    """Reject a grasp as ``nothing_held`` when what stands between the jaws (the median height of
    the centre disc) rises less than this [m] above the ground the pads land on (the highest cell
    under the pads, or the floor where that is lower): pads that would hold a few millimetres of
    depth noise on a bare floor or wall (real sensors' noise rises 5-8 mm in patches; how the 8 mm
    were chosen: docs/experiments.md).  0 turns the check off."""
    max_tcp_height: float = 0.30
    """Highest TCP height above the image plane that the robot reaches [m]."""
    collision_margin: float = 0.003
    """Added to the palm and fingertip half widths in the collision model [m]."""
    pad_hole_fill: int = 0
    """Unknown cells under a finger pad within this many cells of a measured one count as high as
    the highest measured around them when the landing height is found (0: only measured cells
    count, and losing the highest cell under a pad drops the landing height to the next one
    measured).  Off: on synthetic bins it made more grasps flip between accepted and rejected when
    cells went missing, not fewer (``experiments/hole_continuity.py``, docs/experiments.md)."""
    min_known_fraction: float = 0.3
    """Reject when fewer window cells than this have a measured height."""
    coupling_inset: float = 0.05
    """How far inside its collision-free interval c is kept while b is bounded [rad]."""
    slope_statistic: str = "mean"
    """How the surface slopes behind beta and gamma_m are summarised: ``mean`` (the paper: the
    Gaussian-weighted mean across the jaws for b, the strip mean along them for c) or ``median``
    (unweighted medians: of the cells within 2 sigma of the jaw axis for b, of the strip for c): a
    plane gives its slope either way, but in clutter the median follows the surface most cells
    share instead of the steps between objects."""
    b_gain: float = 1.0
    """The desired b is ``b_gain`` * beta before it is clipped into its collision-free interval
    (1: the paper; 0: b only where collisions require it)."""
    c_gain: float = 1.0
    """The desired c is ``c_gain`` * gamma before it is clipped into its collision-free interval
    (1: the paper; 0: c only where collisions require it)."""
    wall_check: bool = True
    """Test the palm and fingers against the bin's walls from the bin's geometry, with the TCP at
    its commanded height (:mod:`binpick.lateral.walls`): the TCP is raised until they clear the
    wall top by ``collision_margin``, or the grasp is rejected as ``wall_collision`` when that
    leaves less than ``min_grasp_depth``.  Off: only the image-based collision intervals, tested
    where the approach is predicted to stop.  On by default from 0.4 (the paired comparison that
    decided it: docs/experiments.md)."""
    swept_wall_check: bool = True
    """With ``wall_check``: test the palm and fingers on their way in too, along the tilted approach
    (a fingertip that ends a few millimetres inside a wall passes over its top on the way down when
    the grasp leans towards it).  On by default from 0.4 (its paired comparison: docs/experiments.md,
    "The walls checked along the way in")."""
    fingertip_floor_check: bool = True
    """Keep every corner of the tilted fingertips ``floor_clearance`` above the floor and inside the
    bin (see ``fingertip_floor_keep_tilt``); False: only the TCP is kept above the floor, and a
    tilted lower fingertip meets the floor first (the approach stops on contact)."""
    fingertip_floor_keep_tilt: bool = True
    """With ``fingertip_floor_check``: keep the tilt and raise the TCP until the lowest corner clears
    the floor (where the approach would stop on contact), then the depth check; False: the tilt is
    reduced first, which takes away the tilt a flat object under a tilted camera needs (camera
    tilted 0.4 rad: 4 against 12 of 16 attempts).  Both on by default since 0.4 (a paired
    comparison on development scenes: docs/experiments.md, "Tilted fingertips over the floor")."""
    fingertip_floor_fallback: bool = False
    """With ``fingertip_floor_keep_tilt``: where raising the TCP would leave the grasp too shallow,
    reduce the tilt instead (as without keep-tilt) rather than reject it."""
    fingertip_floor_contact: bool = False
    """With ``fingertip_floor_check``: where keeping the fingertips over the floor would reject the
    grasp as too shallow, plan it as the check-off controller does (the lower fingertip meets the
    floor and the approach stops on contact) and report it ``collision_free: false``."""
    reject_planar_collisions: bool = False
    """In planar mode, also reject candidates whose b = c = 0 lies outside the collision-free interval."""

    def __post_init__(self) -> None:
        if not 0 < self.visible_slope < self.step_slope <= math.pi / 2:
            raise ConfigError("need 0 < visible_slope < step_slope <= pi/2")
        if not 0 < self.max_lateral_angle < math.pi / 2:
            raise ConfigError("max_lateral_angle must lie in (0, pi/2)")
        for name in ("gaussian_width_factor", "gradient_window", "c_strip_half_width", "centre_radius"):
            if not getattr(self, name) > 0:
                raise ConfigError(f"{name} must be positive")
        if self.pad_hole_fill < 0:
            raise ConfigError("pad_hole_fill must not be negative")
        if self.slope_statistic not in ("mean", "median"):
            raise ConfigError("slope_statistic must be 'mean' or 'median'")
        if min(self.b_gain, self.c_gain) < 0:
            raise ConfigError("b_gain and c_gain must not be negative")
        lengths = (self.grasp_depth, self.floor_clearance, self.collision_margin, self.min_grasp_depth)
        if min(self.certainty, self.min_held_height, *lengths) < 0:
            raise ConfigError(
                "certainty, grasp_depth, floor_clearance, collision_margin, min_grasp_depth and min_held_height "
                "must not be negative"
            )


@dataclass(frozen=True)
class LateralVariant:
    """One lateral choice a learned policy rates: the controller's desired angles, transformed.

    The desired b becomes ``b_scale * b_model + b_offset`` and the desired c likewise [rad], where
    b_model, c_model are the model-based controller's; the result is then clipped into the
    collision-free intervals and to +-``max_lateral_angle`` exactly as the model-based one is, so
    the collision model stays a hard constraint.  ``(1, 0, 1, 0)`` is the model-based controller,
    ``(0, 0, 0, 0)`` the upright gripper (b = c = 0 unless a collision needs a tilt).
    """

    name: str
    b_scale: float = 1.0
    b_offset: float = 0.0
    c_scale: float = 1.0
    c_offset: float = 0.0

    def __post_init__(self) -> None:
        if not self.name or not all(
            math.isfinite(v) for v in (self.b_scale, self.b_offset, self.c_scale, self.c_offset)
        ):
            raise ConfigError(f"a lateral variant needs a name and finite scales and offsets, got {self!r}")

    def desired(self, b_model: float, c_model: float) -> tuple[float, float]:
        """(b, c) [rad] this variant asks for, from the model-based controller's desired angles."""
        return self.b_scale * b_model + self.b_offset, self.c_scale * c_model + self.c_offset


LATERAL_POLICIES = ("model-based", "learned")
"""How a planner chooses b and c: the controller, or a learned-lateral model's rated variants."""

LEARNED_VARIANTS = (
    LateralVariant("model"),
    LateralVariant("upright", 0.0, 0.0, 0.0, 0.0),
    LateralVariant("b+0.2", b_offset=0.2),
    LateralVariant("b-0.2", b_offset=-0.2),
    LateralVariant("c+0.2", c_offset=0.2),
    LateralVariant("c-0.2", c_offset=-0.2),
)
"""The lateral choices of a learned-lateral model (the first is always the model-based one): the
controller's angles, upright, and 0.2 rad (11 deg) tilts either way about each axis.  Fixed before
any was trained or measured; a model's card lists the ones it rates."""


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

    @classmethod
    def rejected(
        cls,
        rejection: Rejection,
        known_fraction: float,
        z: float = math.nan,
        surface_height: float = math.nan,
        stop_height: float = math.nan,
        collision_free: bool = True,
    ) -> Adaptation:
        """A rejection before the angles were computed: b = c = 0, every angle and interval NaN."""
        nan = math.nan
        return cls(
            z,
            0.0,
            0.0,
            nan,
            nan,
            (nan, nan),
            (nan, nan),
            nan,
            nan,
            nan,
            surface_height=surface_height,
            known_fraction=known_fraction,
            stop_height=stop_height,
            rejection=rejection,
            collision_free=collision_free,
        )
