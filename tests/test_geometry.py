import math

import numpy as np
import pytest

from binpick.geometry import (
    Pose,
    abc_from_rotation,
    as_transform,
    invert_transform,
    matrix_from_quaternion,
    quaternion_from_matrix,
    rot_x,
    rot_y,
    rot_z,
    rotation_from_abc,
    transform_points,
)


def test_elementary_rotations_by_hand():
    # A quarter turn about z maps x to y; about x maps y to z; about y maps z to x.
    np.testing.assert_allclose(rot_z(math.pi / 2) @ [1, 0, 0], [0, 1, 0], atol=1e-12)
    np.testing.assert_allclose(rot_x(math.pi / 2) @ [0, 1, 0], [0, 0, 1], atol=1e-12)
    np.testing.assert_allclose(rot_y(math.pi / 2) @ [0, 0, 1], [1, 0, 0], atol=1e-12)


def test_a_is_extrinsic_about_z_then_b_about_rotated_x():
    # a = 90 deg turns the jaw axis x' onto world y; b then rotates about that new axis (world y):
    # the grasp z axis (initially world z) must tilt towards world x... with a right-handed turn
    # about +y, z goes to +x.  Hand check: R = Rz(90) Rx(b): R @ e_z = Rz(90) @ (0, -sin b, cos b)
    # = (sin b, 0, cos b).
    b = 0.3
    z_axis = rotation_from_abc(math.pi / 2, b, 0.0)[:, 2]
    np.testing.assert_allclose(z_axis, [math.sin(b), 0.0, math.cos(b)], atol=1e-12)
    # ... and the jaw axis stays on world y, because b rotates about it.
    np.testing.assert_allclose(rotation_from_abc(math.pi / 2, b, 0.0)[:, 0], [0, 1, 0], atol=1e-12)


def test_c_rotates_about_the_twice_rotated_y_axis():
    # With a = 0, b = 90 deg, the intrinsic y'' axis is world z; c about it turns the jaw axis x
    # towards world y: R @ e_x = Rx(90) @ (cos c, 0, -sin c) = (cos c, sin c, 0).
    c = 0.4
    rotation = rotation_from_abc(0.0, math.pi / 2, c)
    np.testing.assert_allclose(rotation[:, 0], [math.cos(c), math.sin(c), 0.0], atol=1e-12)
    np.testing.assert_allclose(rotation[:, 1], [0, 0, 1], atol=1e-12)


def test_planar_pose_is_identity_orientation_and_approaches_downwards():
    pose = Pose(0.1, -0.2, 0.05, 0.0)
    np.testing.assert_allclose(pose.to_matrix()[:3, :3], np.eye(3))
    np.testing.assert_allclose(pose.approach, [0, 0, -1])


def test_positive_c_leans_palm_towards_plus_x_and_positive_b_towards_minus_y():
    # The documented meaning of the signs (geometry module docstring).
    assert Pose(0, 0, 0, 0.0, 0.0, 0.2).rotation[:, 2][0] > 0
    assert Pose(0, 0, 0, 0.0, 0.2, 0.0).rotation[:, 2][1] < 0


@pytest.mark.parametrize("seed", range(20))
def test_abc_round_trip(seed):
    rng = np.random.default_rng(seed)
    a = rng.uniform(-math.pi, math.pi)
    b, c = rng.uniform(-math.pi / 2 + 1e-3, math.pi / 2 - 1e-3, 2)
    a2, b2, c2 = abc_from_rotation(rotation_from_abc(a, b, c))
    np.testing.assert_allclose([a2, b2, c2], [a, b, c], atol=1e-9)


@pytest.mark.parametrize("seed", range(20))
def test_pose_matrix_and_quaternion_round_trips(seed):
    rng = np.random.default_rng(100 + seed)
    pose = Pose(*rng.uniform(-1, 1, 3), rng.uniform(-3, 3), *rng.uniform(-1.5, 1.5, 2))
    back = Pose.from_matrix(pose.to_matrix())
    np.testing.assert_allclose(back.to_matrix(), pose.to_matrix(), atol=1e-9)
    q = pose.quaternion()
    assert q[0] >= 0 and math.isclose(np.linalg.norm(q), 1.0)
    np.testing.assert_allclose(matrix_from_quaternion(q), pose.rotation, atol=1e-9)
    again = Pose.from_quaternion(pose.translation, q)
    np.testing.assert_allclose(again.to_matrix(), pose.to_matrix(), atol=1e-9)


def test_quaternion_of_hand_checked_rotation():
    # 90 deg about z: q = (cos 45, 0, 0, sin 45).
    np.testing.assert_allclose(
        quaternion_from_matrix(rot_z(math.pi / 2)), [math.sqrt(0.5), 0, 0, math.sqrt(0.5)], atol=1e-12
    )
    # 180 deg about x (trace -1 branch): q = (0, 1, 0, 0).
    np.testing.assert_allclose(quaternion_from_matrix(rot_x(math.pi)), [0, 1, 0, 0], atol=1e-12)


def test_gimbal_lock_decomposition_still_reproduces_the_rotation():
    rotation = rotation_from_abc(0.7, math.pi / 2, 0.3)
    a, b, c = abc_from_rotation(rotation)
    np.testing.assert_allclose(rotation_from_abc(a, b, c), rotation, atol=1e-9)


def test_invert_and_transform_points():
    transform = Pose(0.1, 0.2, 0.3, 0.5, 0.2, -0.1).to_matrix()
    points = np.random.default_rng(0).normal(size=(10, 3))
    back = transform_points(invert_transform(transform), transform_points(transform, points))
    np.testing.assert_allclose(back, points, atol=1e-12)


@pytest.mark.parametrize(
    "matrix, message",
    [
        (np.eye(3), "4x4"),
        (np.diag([2.0, 1.0, 1.0, 1.0]), "not a proper rotation"),
        (np.diag([-1.0, 1.0, 1.0, 1.0]), "not a proper rotation"),
        (np.full((4, 4), np.nan), "NaN"),
        (np.vstack([np.eye(4)[:3], [0, 0, 1, 1]]), "last row"),
    ],
)
def test_bad_transforms_are_refused_with_a_reason(matrix, message):
    with pytest.raises(ValueError, match=message):
        as_transform(matrix, "T_test")


def test_zero_quaternion_is_refused():
    with pytest.raises(ValueError, match="no direction"):
        matrix_from_quaternion([0, 0, 0, 0])


def test_contains_in_plane_agrees_with_contains_for_a_turned_tilted_plane():
    from binpick.geometry import make_transform, rot_z
    from binpick.workspace import Bin

    rng = np.random.default_rng(3)
    bin = Bin((0.3, 0.2), 0.05, T_world_bin=make_transform(rot_z(0.4), (0.5, -0.2, 0.1)))
    tilt = np.array([[1.0, 0.0, 0.0], [0.0, np.cos(0.3), -np.sin(0.3)], [0.0, np.sin(0.3), np.cos(0.3)]])
    T_world_plane = make_transform(rot_z(-0.2) @ tilt, (0.45, -0.15, 0.12))
    x, y = rng.uniform(-0.3, 0.3, (2, 50, 40))
    points = np.stack([x, y, np.zeros_like(x)], -1).reshape(-1, 3) @ T_world_plane[:3, :3].T + T_world_plane[:3, 3]
    for margin in (0.0, 0.01, -0.02):
        expected = bin.contains(points, margin).reshape(x.shape)
        assert 0 < expected.sum() < expected.size
        np.testing.assert_array_equal(bin.contains_in_plane(T_world_plane, x, y, margin), expected)
