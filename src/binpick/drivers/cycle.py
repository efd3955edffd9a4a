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

__all__ = ["ArmLimits", "FR3_LIMITS", "PANDA_LIMITS", "motion_time", "pick_phases"]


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
