"""The model-based adaptive primitive C_bc: height z, lateral angles b and c, collision checks.

Paper Sec. III-B and III-C.  Given an orthographic height image s, a planar grasp (x, y, a) and a
primitive m (pre-shaped width d_m), :meth:`LateralController.adapt` returns the TCP height z and
the angles b, c of the 6-DoF grasp ``Pose(x, y, z, a, b, c)``, or a rejection with its reason
(rejection sampling, step 3 of the primitive: the caller takes the next candidate).

Everything is computed in the grasp frame at angle a: x along the jaw axis, y across the jaws,
heights above the image plane; the orientation is Rz(a) Rx(b) Ry(c).  ``adapt`` runs four named
stages: measure the window (known fraction, surface height, what lies under the finger pads,
slopes), the height z and the depth check, the desired angles beta and gamma, and the coupled
collision-free intervals, from which it decides b and c.  The derivation of every formula, and
where it reads the paper differently, is in ``docs/controller.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from ..gripper import Gripper
from ..ortho import OrthoImage, fill_small_holes
from ..window import crop_window
from ..workspace import Bin
from .config import Adaptation, ControllerMode, LateralConfig, LateralVariant, Rejection
from .fingertips import fingertip_corners, fingertips_clear
from .kernels import WindowStatistics, median_slopes, rectangle_corners, section_limits, window_statistics
from .walls import clear_of_walls, gripper_box_points

__all__ = ["LateralController"]

_MODEL_BASED = LateralVariant("model")
"""The identity variant: the controller's own desired angles."""

_RIM_TOLERANCE = 0.005
"""Pad cells within this of the bin's wall height [m] count as rim, not as objects (depth check) ..."""
_RIM_BAND_CELLS = 1.5
"""... where a pad comes within this many image cells of a wall (the painted rim)."""
_FLOOR_TOLERANCE = 0.001
"""A pad landing within this of a tilted floor plane [m] lands on the floor (depth check)."""


class _DesiredAngles(NamedTuple):
    """The angles the surface asks for, before the collision intervals clip them [rad]."""

    beta: float
    gamma: float
    gamma_l: float
    gamma_r: float
    gamma_m: float


class _Intervals(NamedTuple):
    """Collision-free (lo, hi) of b and of c (section angle) [rad], clipped; and, in planar mode,
    whether the upright gripper (b = 0, c = 0) is free in each section."""

    b: tuple[float, float]
    c: tuple[float, float]
    upright_b_free: bool = True
    upright_c_free: bool = True


@dataclass
class LateralController:
    """C_bc for one gripper (see the module docstring).  Cheap to build; reuse it across frames."""

    gripper: Gripper = field(default_factory=Gripper)
    config: LateralConfig = field(default_factory=LateralConfig)
    _points: dict = field(default_factory=dict, init=False, repr=False, compare=False)
    """Opening [m] -> the points filling the gripper (:func:`~binpick.lateral.walls.gripper_box_points`)."""

    def _sizes(self, pixels_per_metre: float) -> dict:
        """Window sizes [px] (odd, so that the grasp point is a pixel centre) at a resolution."""

        def odd(length: float) -> int:
            return 2 * int(math.ceil(0.5 * length * pixels_per_metre)) + 1

        g = self.gripper
        reach = math.hypot(
            g.considered_height, max(g.palm_half_length, g.palm_half_depth) + self.config.collision_margin
        )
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
        variant: LateralVariant | None = None,
    ) -> Adaptation:
        """z, b, c for the planar grasp (x, y, a) [m, m, rad] in the image's plane frame.

        ``variant`` (a learned policy's lateral choice) transforms the desired angles before they
        are clipped into the collision-free intervals; None: the model-based controller's.

        ``bin`` (optional) enables the ``outside_bin`` check; ``check_depth=False`` skips the
        ``too_shallow`` check (which otherwise comes first and returns before b and c are
        computed: it is cheap, the collision intervals are not).  Never raises for bad depth: a
        window that cannot be adapted comes back with ``rejection`` set.
        """
        mode = ControllerMode(mode)
        cfg = self.config
        width = self.gripper.width(primitive)
        sizes = self._sizes(image.spec.pixels_per_metre)
        window, stats = self._measure(image, x, y, a, width, bin, sizes["gradient"])
        if stats.known_fraction < cfg.min_known_fraction or not math.isfinite(stats.surface):
            return Adaptation.rejected(Rejection.TOO_LITTLE_DEPTH, stats.known_fraction)
        floor = float(bin.floor_height(x, y)) if bin is not None else 0.0  # 0 unless the plane is tilted
        z = max(stats.surface - cfg.grasp_depth, floor + cfg.floor_clearance)
        # Step 5: the approach stops just above the highest known cell under the pads; collisions tested from there.
        stop_height = max(z, stats.pad_top + cfg.floor_clearance)
        if check_depth and (
            rejected := self._depth_rejection(image.spec, stats, z, stop_height, floor, (x, y, a, width), bin)
        ):
            return rejected
        desired = self._desired_angles(window, stats, width, image.spec.pixels_per_metre)
        wanted_b, wanted_c = (variant or _MODEL_BASED).desired(cfg.b_gain * desired.beta, cfg.c_gain * desired.gamma)
        intervals = self._intervals(image, x, y, a, primitive, stop_height, mode, wanted_b, wanted_c, sizes)
        b, c, rejection, collision_free = self._decide(mode, wanted_b, wanted_c, intervals)
        if rejection is None:
            surface = stats.surface if check_depth else None
            b, c, z, rejection, touches = self._clear_of_floor_and_walls(
                image.spec, (x, y, a, width), bin, (b, c, z), intervals, surface, mode
            )
            stop_height, collision_free = max(stop_height, z), collision_free and not touches
        rejection = rejection or self._placement_rejection(image.spec, x, y, a, width, bin, z)
        return Adaptation(
            *(z, b, c, desired.beta, desired.gamma, intervals.b, intervals.c),
            *(desired.gamma_l, desired.gamma_r, desired.gamma_m),
            surface_height=stats.surface,
            known_fraction=stats.known_fraction,
            stop_height=stop_height,
            rejection=rejection,
            collision_free=collision_free,
        )

    def _depth_rejection(self, spec, stats, z: float, stop_height: float, floor: float, planar: tuple, bin):
        """The ``too_shallow`` or ``nothing_held`` rejection of the grasp ``planar`` (x, y, a, width)
        with its TCP at ``z`` [m], or None when it passes both depth checks."""
        cfg, (x, y, a, width) = self.config, planar
        if cfg.min_grasp_depth > 0 and self._too_shallow(spec, stats, z, x, y, a, width, bin):
            shallow = {"z": z, "surface_height": stats.surface, "stop_height": stop_height, "collision_free": False}
            return Adaptation.rejected(Rejection.TOO_SHALLOW, stats.known_fraction, **shallow)
        if cfg.min_held_height > 0 and self._held_height(spec, stats, floor, x, y, a, width, bin) < cfg.min_held_height:
            return Adaptation.rejected(Rejection.NOTHING_HELD, stats.known_fraction, surface_height=stats.surface)
        return None

    def _clear_of_floor_and_walls(self, spec, planar: tuple, bin: Bin | None, pose: tuple, intervals, surface, mode):
        """(b, c, z, rejection or None, whether it touches a wall or the floor) after the checks that need the
        angles: the tilted fingertips above the floor (``fingertip_floor_check``), the gripper above
        the walls (``wall_check``); ``planar`` (x, y, a, width), ``pose`` (b, c, z) as planned,
        ``surface`` [m] or None.  In planar mode a wall collision is reported, not a rejection
        (unless ``reject_planar_collisions``), as the image-based intervals' verdict is."""
        (x, y, a, width), (b, c, z), cfg = planar, pose, self.config
        rejection, touches_floor = None, False
        if (b or c) and cfg.fingertip_floor_check:
            tilt = (b, c, z, intervals.b, intervals.c)
            cleared = fingertips_clear(self.gripper, cfg, spec, planar, bin, tilt, surface)
            touches_floor = cleared[3] is Rejection.TOO_SHALLOW and cfg.fingertip_floor_contact
            b, c, z, rejection = (b, c, z, None) if touches_floor else cleared  # the fingertip meets the floor
        if rejection is None and cfg.wall_check and bin is not None:
            points = self._box_points(width)
            z, rejection = clear_of_walls(points, bin, spec.T_world_plane, (x, y, a, b, c), z, surface, cfg)
        reported = mode is ControllerMode.PLANAR and not cfg.reject_planar_collisions
        if rejection is Rejection.WALL_COLLISION and reported:
            return b, c, z, None, True
        return b, c, z, rejection, touches_floor and rejection is None

    def _box_points(self, width: float) -> np.ndarray:
        """(N, 3) points filling the gripper at opening ``width`` (cached per opening)."""
        if width not in self._points:
            self._points[width] = gripper_box_points(self.gripper, width)
        return self._points[width]

    def _placement_rejection(self, spec, x: float, y: float, a: float, width: float, bin: Bin | None, z: float):
        """``out_of_reach`` for a TCP above ``max_tcp_height``, ``outside_bin`` for a fingertip outside
        the bin, else None (the checks after the angles: they do not depend on them)."""
        if z > self.config.max_tcp_height:
            return Rejection.OUT_OF_REACH
        if bin is not None and not self.fingers_inside_bin(spec, bin, x, y, a, width):
            return Rejection.OUTSIDE_BIN
        return None

    def _measure(
        self, image: OrthoImage, x: float, y: float, a: float, width: float, bin: Bin | None, size: int
    ) -> tuple[np.ndarray, WindowStatistics]:
        """The gradient window s' (size, size) float64 [m] (NaN unknown) around the grasp, and its statistics."""
        cfg, gripper = self.config, self.gripper
        spacing = 1.0 / image.spec.pixels_per_metre
        window = crop_window(image.height, image.spec, x, y, a, size).astype(np.float64)
        window[~np.isfinite(window)] = np.nan  # +-inf from a bad sensor is as unknown as NaN
        pad_inner = 0.5 * width
        # The planner paints the bin's outside as rim (wall height); a finger beside a wall can
        # overlap that paint by a cell without touching the wall.  Walls are the collision model's
        # business, so the depth check looks only at what is lower than the rim.
        rim = bin.wall_height - _RIM_TOLERANCE if bin is not None and bin.wall_height > 0 else math.inf
        settings = (
            spacing,
            max(cfg.centre_radius, spacing),
            pad_inner,
            pad_inner + gripper.finger_thickness,
            0.5 * gripper.finger_width,
            cfg.gaussian_width_factor * gripper.finger_width,
            cfg.c_strip_half_width,
            pad_inner + gripper.finger_thickness,
            rim,
        )
        stats = window_statistics(window, *settings)
        if cfg.pad_hole_fill and stats.known_fraction < 1.0:
            # Slopes come from what was measured; where the fingers land, holes count as high as around them.
            padded = window_statistics(fill_small_holes(window, cfg.pad_hole_fill).astype(np.float64), *settings)
            stats = stats._replace(pad_top=padded.pad_top, pad_top_below_rim=padded.pad_top_below_rim)
        return window, stats

    def _too_shallow(
        self, spec, stats: WindowStatistics, z: float, x: float, y: float, a: float, width: float, bin: Bin | None
    ) -> bool:
        """Whether a finger lands on something so high that the jaws would close over the object's
        top (or on a face too wide to grasp).  Only a raised stop counts: a flat object that the
        floor keeps shallow is not rejected.  Everything under the pads counts, whatever its
        height, except rim paint where a pad comes next to a wall."""
        cfg = self.config
        near_wall = bin is not None and self._pad_near_wall(spec, x, y, a, width, bin)
        landing = (stats.pad_top_below_rim if near_wall else stats.pad_top) + cfg.floor_clearance
        raised = landing > z
        if raised and bin is not None and (bin.floor_plane[1] or bin.floor_plane[2]):
            # A floor tilted against the image plane rises under one pad: landing on it is not raised.
            raised = landing > self._pad_floor(x, y, a, width, bin) + cfg.floor_clearance + _FLOOR_TOLERANCE
        return raised and stats.surface - landing < min(cfg.min_grasp_depth, 0.5 * (stats.surface - z))

    def _held_height(
        self, spec, stats: WindowStatistics, floor: float, x: float, y: float, a: float, width: float, bin: Bin | None
    ) -> float:
        """[m] How far the centre disc's median height rises above the ground the pads land on: the
        highest cell under the pads measured from the floor there, added to the floor at the centre
        (``floor`` [m]; a tilted floor rises under one pad without being ground to hold)."""
        tilted = bin is not None and (bin.floor_plane[1] or bin.floor_plane[2])
        pad_floor = self._pad_floor(x, y, a, width, bin) if tilted else floor
        near_wall = bin is not None and self._pad_near_wall(spec, x, y, a, width, bin)
        pad_top = stats.pad_top_below_rim if near_wall else stats.pad_top  # rim paint is not ground
        above_floor = pad_top - pad_floor if math.isfinite(pad_top) else 0.0
        return stats.surface - (floor + max(0.0, above_floor))

    def _pad_floor(self, x: float, y: float, a: float, width: float, bin: Bin) -> float:
        """[m] The highest point of ``bin``'s floor under the finger pads of the grasp (x, y, a)."""
        corners = rectangle_corners(x, y, a, 0.5 * width + self.gripper.finger_thickness, self.gripper.finger_width)
        return float(np.max(bin.floor_height(*corners)))

    def _pad_near_wall(self, spec, x: float, y: float, a: float, width: float, bin: Bin) -> bool:
        """Whether a finger pad of the grasp (x, y, a) [m, m, rad] in ``spec``'s plane comes within
        ``_RIM_BAND_CELLS`` image cells of the bin's inner walls (where the rim paint can lie under it)."""
        if bin.wall_height <= 0:
            return False
        xs, ys = rectangle_corners(
            x, y, a, 0.5 * width + self.gripper.finger_thickness, 0.5 * self.gripper.finger_width
        )
        band = _RIM_BAND_CELLS / spec.pixels_per_metre
        return not bool(bin.contains_in_plane(spec.T_world_plane, xs, ys, margin=band).all())

    def _desired_angles(
        self, window: np.ndarray, stats: WindowStatistics, width: float, pixels_per_metre: float
    ) -> _DesiredAngles:
        """beta (the slope across the jaws) and gamma (jaw-side surfaces and the mean slope along
        them) before clipping, in the sections' angles [rad] (docs/controller.md)."""
        cfg, gripper = self.config, self.gripper
        slope_y, slope_x = stats.slope_y, stats.slope_x
        if cfg.slope_statistic == "median":
            slope_y, slope_x = median_slopes(
                window,
                1.0 / pixels_per_metre,
                2.0 * cfg.gaussian_width_factor * gripper.finger_width,
                cfg.c_strip_half_width,
                0.5 * width + gripper.finger_thickness,
            )
        beta = math.atan(slope_y) if math.isfinite(slope_y) else 0.0
        gamma_m = -math.atan(slope_x) if math.isfinite(slope_x) else 0.0
        omega_l = math.atan(stats.left_max) if math.isfinite(stats.left_max) else math.pi / 2
        omega_r = math.atan(stats.right_min) if math.isfinite(stats.right_min) else -math.pi / 2
        gamma_l, gamma_r = -omega_l, -omega_r
        v_l, v_r = (
            min(max((cfg.step_slope - abs(w)) / (cfg.step_slope - cfg.visible_slope), 0.0), 1.0)
            for w in (omega_l, omega_r)
        )
        visible = max(v_l, v_r)
        gamma_side = (v_l * gamma_l + v_r * gamma_r) / (v_l + v_r) if visible > 0 else 0.0
        gamma = (gamma_m + cfg.certainty * visible * gamma_side) / (1.0 + cfg.certainty * visible)
        return _DesiredAngles(beta, gamma, gamma_l, gamma_r, gamma_m)

    def _intervals(
        self,
        image: OrthoImage,
        x: float,
        y: float,
        a: float,
        primitive: int,
        stop_height: float,
        mode: ControllerMode,
        wanted_b: float,
        wanted_c: float,
        sizes: dict,
    ) -> _Intervals:
        """The collision-free intervals of b and c [rad], clipped to +-``max_lateral_angle``.

        The paper treats b and c separately; a wall along one axis then blocks the other angle's
        section too.  So c is bounded first (gripper upright across the jaws), then b with the
        gripper tilted by that c, then c again with the gripper tilted by that b.
        """
        cfg = self.config
        limit = cfg.max_lateral_angle
        spacing = 1.0 / image.spec.pixels_per_metre
        patch_b = self._section_patch(image, x, y, a, sizes["along"], sizes["reach"], across_jaws=True)
        patch_c = self._section_patch(image, x, y, a, sizes["across"], sizes["reach"], across_jaws=False)
        c_upright = self._interval(patch_c, spacing, stop_height, primitive, 0.0, across_jaws=False)
        if mode is ControllerMode.PLANAR:  # the planar gripper stays upright: no coupling to compute
            b_upright = self._interval(patch_b, spacing, stop_height, primitive, 0.0, across_jaws=True)
            return _Intervals(
                self._clipped(b_upright, limit),
                self._clipped(c_upright, limit),
                b_upright[0] <= 0.0 <= b_upright[1],
                c_upright[0] <= 0.0 <= c_upright[1],
            )
        c_interval = self._clipped(c_upright, limit)
        # For the b pass, c stays a little inside its interval: at the interval's edge the palm
        # just touches the obstacle in the c section, and the b section's footprint model (a
        # shift by r_z tan c) is slightly more conservative, so it would still see the touch.
        inset = min(cfg.coupling_inset, 0.5 * (c_interval[1] - c_interval[0]))
        c_first = float(np.clip(wanted_c, c_interval[0] + inset, c_interval[1] - inset)) if inset >= 0 else 0.0
        b_interval = self._clipped(self._interval(patch_b, spacing, stop_height, primitive, c_first, True), limit)
        b_chosen = float(np.clip(wanted_b, *b_interval)) if b_interval[0] <= b_interval[1] else 0.0
        c_interval = self._clipped(self._interval(patch_c, spacing, stop_height, primitive, b_chosen, False), limit)
        return _Intervals(b_interval, c_interval)

    def _decide(
        self, mode: ControllerMode, wanted_b: float, wanted_c: float, intervals: _Intervals
    ) -> tuple[float, float, Rejection | None, bool]:
        """(b, c [rad] of the pose, the collision rejection or None, whether the grasp is collision-free)."""
        if mode is ControllerMode.PLANAR:
            collision_free = intervals.upright_b_free and intervals.upright_c_free
            rejection = None
            if self.config.reject_planar_collisions and not collision_free:
                rejection = (
                    Rejection.NO_COLLISION_FREE_B if not intervals.upright_b_free else Rejection.NO_COLLISION_FREE_C
                )
            return 0.0, 0.0, rejection, collision_free
        (b_lo, b_hi), (c_lo, c_hi) = intervals.b, intervals.c
        if b_lo > b_hi:
            return 0.0, 0.0, Rejection.NO_COLLISION_FREE_B, False
        if c_lo > c_hi:
            return 0.0, 0.0, Rejection.NO_COLLISION_FREE_C, False
        b = float(np.clip(wanted_b, b_lo, b_hi))
        c_section = float(np.clip(wanted_c, c_lo, c_hi))
        c = math.atan(math.tan(c_section) * math.cos(b))  # the Euler angle giving that section angle
        return b, c, None, True

    @staticmethod
    def _clipped(interval: tuple[float, float], limit: float) -> tuple[float, float]:
        return (max(interval[0], -limit), min(interval[1], limit))

    def _section_patch(
        self, image: OrthoImage, x: float, y: float, a: float, axis_cells: int, section_cells: int, across_jaws: bool
    ) -> np.ndarray:
        """Heights (axis_cells, section_cells) [m] around the grasp in section coordinates.

        Axis 0 runs along the rotation axis (x_grasp for b, y_grasp for c), axis 1 across it in the
        section plane, growing towards the side that a positive coordinate names (+y for b, +x for c).
        """
        if across_jaws:
            patch = crop_window(image.height, image.spec, x, y, a, (section_cells, axis_cells))[::-1].T
        else:  # rows run along -y in a window: flip them so that axis 0 grows with +y
            patch = crop_window(image.height, image.spec, x, y, a, (axis_cells, section_cells))[::-1]
        return np.where(np.isfinite(patch), patch, np.nan)

    def _interval(
        self, patch: np.ndarray, spacing: float, z: float, primitive: int, other_tilt: float, across_jaws: bool
    ) -> tuple[float, float]:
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
        alpha_plus, alpha_minus = section_limits(
            np.ascontiguousarray(patch, dtype=np.float64),
            spacing,
            z,
            lean,
            across_jaws,
            palm_axis_half,
            pad_centre,
            0.5 * g.finger_thickness + 0.5 * spacing,
            0.5 * g.finger_width + 0.5 * spacing,
            section.enclosed_half_width,
            section.finger_length,
            section.considered_height,
            section.finger_half_width + margin,
            section.palm_half_width + margin,
        )
        if across_jaws:  # b leans the palm towards -y: +y obstacles bound b from below
            return alpha_plus - math.pi / 2, math.pi / 2 - alpha_minus
        return alpha_minus - math.pi / 2, math.pi / 2 - alpha_plus  # c leans towards +x

    def fingertip_corners(self, x: float, y: float, a: float, b: float, c: float, width: float):
        """See :func:`binpick.lateral.fingertips.fingertip_corners` (this controller's gripper)."""
        return fingertip_corners(self.gripper, x, y, a, b, c, width)

    def fingers_inside_bin(self, spec, bin: Bin, x, y, a, width: float) -> np.ndarray:
        """Whether both fingertips of grasps (x, y, a) [m, m, rad] in ``spec``'s plane frame, at
        opening ``width`` [m], lie inside the bin's inner footprint (the ``outside_bin`` check).

        ``x``, ``y``, ``a``: arrays of one shape (or scalars); returns a bool array of that shape.
        Vectorised so that the planner can mask a whole grid of candidates at once.
        """
        xs, ys = rectangle_corners(
            x, y, a, 0.5 * width + self.gripper.finger_thickness, 0.5 * self.gripper.finger_width
        )
        return bin.contains_in_plane(spec.T_world_plane, xs, ys).all(axis=0)
