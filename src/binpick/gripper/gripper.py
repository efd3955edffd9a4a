"""The parallel-jaw gripper: geometry, collision model and primitives (paper Sec. III-B, III-C).

All lengths in metres, in the ``grasp`` frame of :mod:`binpick.geometry` (jaws along x, palm
towards +z, TCP between the fingertips).  The simulator builds its gripper from the same numbers,
so the controller's collision model and the physics agree.

::

            +---------------------------+   z = d_u  (considered gripper height)
            |           palm            |
            +---------------------------+   z = d_l  (finger length)
                 |  |           |  |
                 |  |           |  |        fingers: thickness t along x, width w along y
                 |__|     .     |__|        z = 0: fingertips; "." = TCP
               x = -d/2        x = +d/2     d = current opening (primitive width d_m)

Paper symbols: d_l = ``finger_length``, d_u = ``considered_height``, r = ``palm_half_length``
(rotation c, section along the jaws) or ``palm_half_depth`` (rotation b, section across the
jaws), d_m = ``primitive_widths[m]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from ..errors import ConfigError

__all__ = ["Gripper", "SectionModel", "SHORT_FINGER_LENGTH", "PAPER_WIDTHS", "ANY_GRIPPER_WIDTHS"]

SHORT_FINGER_LENGTH = 0.04
"""Finger length [m] of the "short fingers" variant: shorter than the default 8 cm bin walls."""
PAPER_WIDTHS = (0.025, 0.04, 0.055, 0.07)
"""The four pre-shaped openings d_m [m] of the paper's primitives (and of the first shipped models)."""
ANY_GRIPPER_WIDTHS = (0.02, 0.035, 0.05, 0.065, 0.08, 0.10)
"""Openings [m] of models trained for any gripper: from small electric grippers (2F-85: 8.5 cm
stroke) to wide ones (Franka hand: 8 cm; 2F-140: 14 cm); a gripper plans with those it can open."""


@dataclass(frozen=True)
class SectionModel:
    """The gripper's outline in one 2-D section through the grasp axis (symmetric about it).

    In (along, across) coordinates measured from the TCP along the grasp axis (towards the palm)
    and across it, the gripper is the union of two rectangles: the fingers
    [0, ``finger_length``] x [``enclosed_half_width``, ``finger_half_width``] (and mirrored) and
    the palm [``finger_length``, ``considered_height``] x [-``palm_half_width``,
    +``palm_half_width``].  Across the jaws (angle b) the fingers are one strip of half the jaw face
    width; along the jaws (angle c) they are two pads from d_m / 2 to d_m / 2 + finger thickness,
    and what lies between them (``enclosed_half_width`` = d_m / 2) is what they grasp.
    """

    finger_half_width: float
    palm_half_width: float
    finger_length: float
    considered_height: float
    enclosed_half_width: float = 0.0

    def __post_init__(self) -> None:
        if not (self.finger_half_width > 0 and self.palm_half_width > 0):
            raise ConfigError("finger and palm half widths must be positive")
        if not 0 <= self.enclosed_half_width < self.finger_half_width:
            raise ConfigError("need 0 <= enclosed_half_width < finger_half_width")
        if not 0 < self.finger_length < self.considered_height:
            raise ConfigError("need 0 < finger_length < considered_height")

    def inflated(self, margin: float) -> "SectionModel":
        """The same outline grown by ``margin`` [m] outwards (a safety margin for collisions)."""
        return SectionModel(
            self.finger_half_width + margin,
            self.palm_half_width + margin,
            self.finger_length,
            self.considered_height,
            self.enclosed_half_width,
        )


@dataclass(frozen=True)
class Gripper:
    """A parallel-jaw gripper and its pre-shaped primitives.

    Attributes
    ----------
    finger_length
        d_l: from the fingertips to the palm [m].
    palm_height
        Height of the palm above the fingers [m]; d_u = d_l + palm_height is the considered
        gripper height of the collision model (above it the robot flange is assumed clear).
    palm_half_length
        Half of the palm's extent along the jaw axis x [m] (r in the section of angle c).
    palm_half_depth
        Half of the palm's extent across the jaws, along y [m] (r in the section of angle b).
    finger_width
        Extent of a finger (jaw face) along y [m].  Also sets the Gaussian weighting of angle b.
    finger_thickness
        Extent of a finger along x [m].
    max_stroke
        Largest opening between the inner jaw faces [m].
    primitive_widths
        d_m for each primitive m [m]: the pre-shaped openings, narrowest first.  Left out (None):
        those of the paper's four (:data:`PAPER_WIDTHS`) that the stroke allows, or the stroke
        itself when it is narrower than all of them.  A planner plans with its model's openings
        that the stroke allows and writes them here (:meth:`with_widths`).
    """

    finger_length: float = 0.10
    palm_height: float = 0.06
    palm_half_length: float = 0.06
    palm_half_depth: float = 0.025
    finger_width: float = 0.02
    finger_thickness: float = 0.01
    max_stroke: float = 0.08
    primitive_widths: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        if self.primitive_widths is None:
            widths = self.openable(PAPER_WIDTHS) if isinstance(self.max_stroke, (int, float)) else ()
            object.__setattr__(self, "primitive_widths", widths or (self.max_stroke,))
        object.__setattr__(self, "primitive_widths", tuple(float(w) for w in self.primitive_widths))
        for name in (
            "finger_length",
            "palm_height",
            "palm_half_length",
            "palm_half_depth",
            "finger_width",
            "finger_thickness",
            "max_stroke",
        ):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ConfigError(f"{name} must be a positive length [m], got {value!r}")
            if value > 2.0:
                raise ConfigError(f"{name} = {value} m is implausible for a gripper (unit mm?)")
        if not self.primitive_widths:
            raise ConfigError("need at least one primitive width")
        if any(not 0 < w <= self.max_stroke + 1e-6 for w in self.primitive_widths):
            raise ConfigError(
                f"primitive widths {self.primitive_widths} must lie in (0, max_stroke = {self.max_stroke}]"
            )
        if list(self.primitive_widths) != sorted(self.primitive_widths):
            raise ConfigError("primitive widths must be sorted, narrowest first")
        self.section_c(len(self.primitive_widths) - 1)  # validates the widest opening's model
        self.section_b()

    @property
    def considered_height(self) -> float:
        """d_u = d_l + palm height [m]."""
        return self.finger_length + self.palm_height

    @property
    def primitive_count(self) -> int:
        return len(self.primitive_widths)

    def width(self, primitive: int) -> float:
        """Pre-shaped opening d_m of primitive ``primitive`` [m]."""
        if not 0 <= primitive < len(self.primitive_widths):
            raise ValueError(f"primitive {primitive} does not exist (have {len(self.primitive_widths)})")
        return self.primitive_widths[primitive]

    def section_b(self) -> SectionModel:
        """Outline across the jaws (the y-z plane): rotation b is about the jaw axis."""
        return SectionModel(0.5 * self.finger_width, self.palm_half_depth, self.finger_length, self.considered_height)

    def section_c(self, primitive: int) -> SectionModel:
        """Outline along the jaws (the x-z plane) at the opening of ``primitive``: rotation c."""
        inner = 0.5 * self.width(primitive)
        return SectionModel(
            inner + self.finger_thickness, self.palm_half_length, self.finger_length, self.considered_height, inner
        )

    def openable(self, widths) -> tuple[float, ...]:
        """The openings [m] among ``widths`` that this gripper's stroke allows (1e-6 m tolerance)."""
        return tuple(float(w) for w in widths if w <= self.max_stroke + 1e-6)

    def with_widths(self, widths) -> "Gripper":
        """This gripper pre-shaped to ``widths`` [m] (each within the stroke)."""
        return replace(self, primitive_widths=tuple(widths))

    def with_short_fingers(self, finger_length: float = SHORT_FINGER_LENGTH) -> "Gripper":
        """The paper's "short fingers" variant: fingers shorter than the bin walls are high."""
        return replace(self, finger_length=finger_length)
