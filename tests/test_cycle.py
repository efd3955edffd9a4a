"""The arm's time model: trapezoidal joint motions, and the phases of a pick."""

import numpy as np
import pytest

from binpick.drivers.cycle import FR3_LIMITS, PANDA_LIMITS, ArmLimits, JointMotion, motion_time, pick_phases

ONE_JOINT = ArmLimits((1.0,) * 7, (2.0,) * 7)


@pytest.mark.parametrize(
    "distance, seconds",
    [
        (0.0, 0.0),
        (0.125, 0.5),  # never at full speed: 2 sqrt(d / a)
        (2.0, 2.5),  # d / v + v / a
    ],
)
def test_a_joint_motion_takes_its_trapezoid_s_time(distance, seconds):
    assert motion_time(np.zeros(7), np.r_[distance, np.zeros(6)], ONE_JOINT) == pytest.approx(seconds)


def test_the_slowest_joint_sets_the_time_and_a_lower_dynamics_factor_slows_it():
    q1 = np.array([0.5, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.04, 0.04])  # the fingers are no arm joints
    assert motion_time(np.zeros(9), q1, ONE_JOINT) == pytest.approx(2.5)
    half = ArmLimits(ONE_JOINT.velocity, ONE_JOINT.acceleration, dynamics_factor=0.5)
    assert motion_time(np.zeros(9), q1, half) == pytest.approx(2.0 / 0.5 + 0.5 / 1.0)


def test_a_pick_s_phases_follow_its_postures():
    q = [np.full(7, k, dtype=float) for k in range(6)]
    postures = [("pre_grasp", q[1]), ("grasp", q[2]), ("lift", q[3]), ("retreat", q[4])]
    phases = pick_phases(postures, q[0], q[5], opening=0.05, hand_speed=0.1, limits=ONE_JOINT)
    step = motion_time(q[0], q[1], ONE_JOINT)
    assert phases == pytest.approx(
        {
            "to_pre_grasp": step,
            "approach": step,
            "lift": step,
            "retreat": step,
            "close": 0.5,
            "to_place": step,
            "open": 0.5,
        }
    )


@pytest.mark.parametrize("limits", [PANDA_LIMITS, FR3_LIMITS])
def test_a_joint_motion_stays_on_its_line_within_every_limit_and_ends_where_it_should(limits):
    rng = np.random.default_rng(3)
    for _ in range(5):
        start, end = rng.uniform(-1, 1, 9), rng.uniform(-1, 1, 9)
        motion = JointMotion.between(start, end, limits)
        times = np.linspace(0.0, motion.duration, 4001)
        path = np.array([motion.at(t) for t in times])[:, :7]
        velocity = np.diff(path, axis=0) / np.diff(times)[:, None]
        acceleration = np.diff(velocity, axis=0) / np.diff(times)[1:, None]
        assert np.all(np.abs(velocity).max(axis=0) <= np.array(limits.velocity) * 1.001)
        assert np.all(np.abs(acceleration).max(axis=0) <= np.array(limits.acceleration) * 1.01)
        assert np.allclose(path[-1], end[:7]) and np.allclose(path[0], start[:7])
        share = (path - start[:7]) / (end[:7] - start[:7])  # one profile for every joint: a straight line
        assert np.allclose(share, share[:, :1], atol=1e-9)
        assert motion_time(start, end, limits) <= motion.duration + 1e-9
