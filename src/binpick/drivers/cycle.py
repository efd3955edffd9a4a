"""How long an arm takes for a pick: joint motions under its velocity and acceleration limits.

A pick's phases, from the posture where the last one dropped its object: ``to_pre_grasp`` (a joint
motion), ``approach`` (pre-grasp to grasp), ``close`` (the hand, at its speed), ``lift`` and
``retreat``, ``to_place`` (a joint motion to the place posture) and ``open``.  Each joint motion
between two postures takes the time of its slowest joint under a trapezoidal velocity profile
(synchronised joints: what a robot's joint-space planner does at its limits); a Cartesian segment
is the sum over the IK postures along it (:meth:`binpick.drivers.reach.ArmReach.follow`).  Jerk
limits and controller settling are left out: the times are a lower bound of the arm's.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["ArmLimits", "FR3_LIMITS", "PANDA_LIMITS", "JointMotion", "motion_time", "pick_phases"]


@dataclass(frozen=True)
class ArmLimits:
    """(7,) joint velocity [rad/s] and acceleration [rad/s^2] limits, and the share of them used."""

    velocity: tuple[float, ...]
    acceleration: tuple[float, ...]
    dynamics_factor: float = 1.0


FR3_LIMITS = ArmLimits((2.62, 2.62, 2.62, 2.62, 5.26, 4.18, 5.26), (10.0,) * 7)
"""Franka Research 3 (datasheet)."""
PANDA_LIMITS = ArmLimits((2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61), (15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0))
"""Franka Emika Panda (libfranka's limits)."""


def motion_time(q0: np.ndarray, q1: np.ndarray, limits: ArmLimits) -> float:
    """Seconds of a synchronised joint motion from ``q0`` to ``q1`` ((7,) or more, the arm's first 7)."""
    distance = np.abs(np.asarray(q1, dtype=float)[:7] - np.asarray(q0, dtype=float)[:7])
    velocity = np.array(limits.velocity) * limits.dynamics_factor
    acceleration = np.array(limits.acceleration) * limits.dynamics_factor
    ramp = velocity**2 / acceleration  # the distance of accelerating to full speed and back
    times = np.where(
        distance < ramp, 2.0 * np.sqrt(distance / acceleration), distance / velocity + velocity / acceleration
    )
    return float(times.max())


@dataclass(frozen=True)
class JointMotion:
    """A motion from ``start`` to ``end`` ((7,) or more joint positions [rad]) in which every joint
    follows one trapezoidal profile shape (accelerating for ``ramp`` of ``duration`` [s], cruising,
    braking as long), as short as each joint's velocity and acceleration limits allow.

    Unlike :func:`motion_time` (each joint's own fastest profile, the slowest one counted) the
    joints stay on the straight line in joint space, as the arm executes it
    (:mod:`binpick.drivers.arm_physics`); it is never faster than :func:`motion_time`.
    """

    start: np.ndarray
    end: np.ndarray
    duration: float
    ramp: float

    @classmethod
    def between(cls, start: np.ndarray, end: np.ndarray, limits: ArmLimits) -> "JointMotion":
        start, end = np.asarray(start, dtype=float), np.asarray(end, dtype=float)
        distance = np.abs(end[:7] - start[:7])
        velocity = np.array(limits.velocity) * limits.dynamics_factor
        acceleration = np.array(limits.acceleration) * limits.dynamics_factor
        best = (0.0, 0.5)
        for share in np.linspace(0.02, 0.5, 49):  # the ramp's share of the motion
            # Peak speed d / (T (1 - r)) and acceleration d / (r (1 - r) T^2) within every joint's limits.
            duration = max(
                float(np.max(distance / (velocity * (1.0 - share)))),
                float(np.max(np.sqrt(distance / (acceleration * share * (1.0 - share))))),
            )
            if best[0] == 0.0 or duration < best[0]:
                best = (duration, float(share))
        return cls(start, end, best[0], best[1] * best[0])

    def at(self, t: float) -> np.ndarray:
        """Joint positions at ``t`` [s] from the start (clamped to the motion)."""
        T, ramp = self.duration, self.ramp
        if T <= 0.0:
            return self.end.copy()
        t = min(max(t, 0.0), T)
        peak = 1.0 / (ramp * (T - ramp))  # the normalised acceleration
        if t < ramp:
            s = 0.5 * peak * t * t
        elif t <= T - ramp:
            s = peak * ramp * (t - 0.5 * ramp)
        else:
            s = 1.0 - 0.5 * peak * (T - t) ** 2
        return self.start + s * (self.end - self.start)


def pick_phases(
    postures: list, start: np.ndarray, place: np.ndarray, opening: float, hand_speed: float, limits: ArmLimits
) -> dict:
    """Seconds per phase of one pick (see the module docstring): ``postures`` [(name, q)] along the
    waypoints as :meth:`ArmReach.follow` gives them, ``start`` and ``place`` (nq,) postures,
    ``opening`` [m] and ``hand_speed`` [m/s] of the hand."""
    phases = {"to_pre_grasp": motion_time(start, postures[0][1], limits)}
    for (_, before), (name, after) in zip(postures, postures[1:]):
        phase = "approach" if name == "grasp" else name
        phases[phase] = phases.get(phase, 0.0) + motion_time(before, after, limits)
    phases["close"] = opening / hand_speed
    phases["to_place"] = motion_time(postures[-1][1], place, limits)
    phases["open"] = opening / hand_speed
    return phases
