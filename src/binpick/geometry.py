"""Rigid transforms and the grasp pose convention, written down once.

Frames (all right-handed, SI units: metres and radians)
-------------------------------------------------------
``world``
    The cell's fixed frame, z pointing up (against gravity).
``cam``
    The optical frame of a pinhole camera, OpenCV convention: x to the right of the image,
    y down the image, z along the optical axis into the scene.
``plane``
    The frame of an orthographic image (see :mod:`binpick.ortho`): origin at the centre of the
    imaged rectangle on the reference plane (normally the bin floor), z along the plane normal
    towards the camera, x along the image columns (to the right), y along the image rows *upwards*
    (so row index grows with -y).  Heights in an orthographic image are z in this frame.
``grasp``
    The tool frame of a planned grasp.  Its origin is the tool centre point (TCP): the point
    midway between the two fingertips.  At a = b = c = 0 it is parallel to the ``plane`` frame.
    - x_grasp is the **jaw axis**: the two jaws sit at x = -d/2 and x = +d/2 and close along x.
      (This follows the paper's Fig. 2b, where the stroke d_m is drawn along x.)
    - z_grasp points from the fingertips back towards the palm.  The approach motion is along
      **-z_grasp** (for a top-down grasp, straight down), i.e. z_grasp is the outward surface
      normal that the gripper aligns with.
    - y_grasp = z_grasp x x_grasp completes the frame; it runs along the jaw faces.

Grasp pose (x, y, z, a, b, c)
-----------------------------
As in the paper (Sec. III-A): the translation (x, y, z) of the TCP, then the rotation

    R = Rz(a) @ Rx(b) @ Ry(c)

i.e. an extrinsic rotation a about the z axis of the reference frame, followed by an intrinsic
rotation b about the rotated x' axis (the jaw axis) and an intrinsic rotation c about the twice
rotated y' axis.  Consequences that the rest of the library relies on:

- b tilts the approach direction *across* the jaws (in the y-z plane of the grasp): its main use is
  collision avoidance.  With b > 0 the palm leans towards -y_grasp.
- c tilts the approach *within* the plane of the two jaws (x-z plane): it changes how the jaws
  meet the object, i.e. the grasp quality.  With c > 0 the palm leans towards +x_grasp.
- Planar grasps are b = c = 0; the paper's ranges are a in [-pi, pi], b, c in [-pi/2, pi/2].
  A parallel-jaw grasp is symmetric under a -> a + pi.

Quaternions are scalar first, (w, x, y, z), as in MuJoCo.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "Pose",
    "rot_x",
    "rot_y",
    "rot_z",
    "rotation_from_abc",
    "abc_from_rotation",
    "quaternion_from_matrix",
    "matrix_from_quaternion",
    "make_transform",
    "as_transform",
    "invert_transform",
    "transform_points",
]

_ORTHONORMAL_TOLERANCE = 1e-5
"""Largest deviation |R^T R - I| accepted for a rotation read from user input."""


def rot_x(angle: float) -> np.ndarray:
    """Rotation matrix (3, 3) float64 about x by ``angle`` [rad]."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(angle: float) -> np.ndarray:
    """Rotation matrix (3, 3) float64 about y by ``angle`` [rad]."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(angle: float) -> np.ndarray:
    """Rotation matrix (3, 3) float64 about z by ``angle`` [rad]."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rotation_from_abc(a: float, b: float, c: float) -> np.ndarray:
    """The paper's orientation: ``Rz(a) @ Rx(b) @ Ry(c)``, a (3, 3) float64 matrix."""
    return rot_z(a) @ rot_x(b) @ rot_y(c)


def abc_from_rotation(rotation: np.ndarray) -> tuple[float, float, float]:
    """Inverse of :func:`rotation_from_abc`.

    Returns (a, b, c) with b in [-pi/2, pi/2] and a, c in (-pi, pi].  Every rotation has such a
    decomposition; orientations whose z axis points downwards need |c| > pi/2.  At the
    singularity |b| = pi/2 (approach horizontal and along y), c is set to 0.

    Derivation: with R = Rz(a) Rx(b) Ry(c), the bottom row is (-cos b sin c, sin b, cos b cos c)
    and the middle column is (-sin a cos b, cos a cos b, sin b).
    """
    r = np.asarray(rotation, dtype=float)
    b = float(np.arcsin(np.clip(r[2, 1], -1.0, 1.0)))
    if np.cos(b) > 1e-9:
        a = float(np.arctan2(-r[0, 1], r[1, 1]))
        c = float(np.arctan2(-r[2, 0], r[2, 2]))
    else:
        # Gimbal lock: only a + c (or a - c) is defined; put all of it into a.
        a = float(np.arctan2(r[1, 0], r[0, 0]))
        c = 0.0
    return a, b, c


def quaternion_from_matrix(rotation: np.ndarray) -> np.ndarray:
    """Unit quaternion (4,) float64, scalar first (w, x, y, z), with w >= 0."""
    r = np.asarray(rotation, dtype=float)
    trace = r[0, 0] + r[1, 1] + r[2, 2]
    # Shepperd's method: branch on the largest diagonal term for numerical stability.
    if trace > 0.0:
        s = 2.0 * np.sqrt(1.0 + trace)
        q = np.array([0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s])
    elif r[0, 0] > r[1, 1] and r[0, 0] > r[2, 2]:
        s = 2.0 * np.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2])
        q = np.array([(r[2, 1] - r[1, 2]) / s, 0.25 * s, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s])
    elif r[1, 1] > r[2, 2]:
        s = 2.0 * np.sqrt(1.0 + r[1, 1] - r[0, 0] - r[2, 2])
        q = np.array([(r[0, 2] - r[2, 0]) / s, (r[0, 1] + r[1, 0]) / s, 0.25 * s, (r[1, 2] + r[2, 1]) / s])
    else:
        s = 2.0 * np.sqrt(1.0 + r[2, 2] - r[0, 0] - r[1, 1])
        q = np.array([(r[1, 0] - r[0, 1]) / s, (r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, 0.25 * s])
    q /= np.linalg.norm(q)
    return -q if q[0] < 0.0 else q


def matrix_from_quaternion(quaternion: np.ndarray) -> np.ndarray:
    """Rotation matrix (3, 3) float64 from a quaternion (w, x, y, z); it is normalised first."""
    q = np.asarray(quaternion, dtype=float).reshape(4)
    norm = np.linalg.norm(q)
    if not np.isfinite(norm) or norm < 1e-12:
        raise ValueError(f"quaternion {q.tolist()} has no direction (norm {norm})")
    w, x, y, z = q / norm
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def make_transform(rotation: np.ndarray, translation: np.ndarray) -> np.ndarray:
    """Homogeneous transform (4, 4) float64 from a (3, 3) rotation and a (3,) translation [m]."""
    transform = np.eye(4)
    transform[:3, :3] = rotation
    transform[:3, 3] = np.asarray(translation, dtype=float).reshape(3)
    return transform


def as_transform(value, name: str = "transform") -> np.ndarray:
    """Validate a user-given rigid transform and return it as a (4, 4) float64 array.

    Accepts anything array-like of shape (4, 4).  The rotation block must be orthonormal with
    determinant +1 (within 1e-5) and the last row must be (0, 0, 0, 1); otherwise a ValueError
    names ``name`` and says what is wrong.
    """
    transform = np.asarray(value, dtype=float)
    if transform.shape != (4, 4):
        raise ValueError(f"{name} must be a 4x4 matrix, got shape {transform.shape}")
    if not np.all(np.isfinite(transform)):
        raise ValueError(f"{name} contains NaN or inf")
    if not np.allclose(transform[3], [0.0, 0.0, 0.0, 1.0], atol=1e-9):
        raise ValueError(f"{name} must have last row (0, 0, 0, 1), got {transform[3].tolist()}")
    rotation = transform[:3, :3]
    error = np.abs(rotation.T @ rotation - np.eye(3)).max()
    if error > _ORTHONORMAL_TOLERANCE or np.linalg.det(rotation) < 0.0:
        raise ValueError(
            f"{name} rotation block is not a proper rotation (|R^T R - I| = {error:.2e}, "
            f"det = {np.linalg.det(rotation):.4f})"
        )
    return transform


def invert_transform(transform: np.ndarray) -> np.ndarray:
    """Inverse (4, 4) of a rigid transform, using R^T rather than a general matrix inverse."""
    rotation = transform[:3, :3]
    return make_transform(rotation.T, -rotation.T @ transform[:3, 3])


def transform_points(transform: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Apply a (4, 4) transform to points (..., 3); returns the same shape and float64."""
    points = np.asarray(points, dtype=float)
    return points @ transform[:3, :3].T + transform[:3, 3]


@dataclass(frozen=True)
class Pose:
    """A 6-DoF pose in the paper's parametrisation (see the module docstring).

    Attributes are the TCP position x, y, z [m] and the angles a, b, c [rad], expressed in a
    reference frame that the owner names (the ``plane`` frame of an orthographic image, or
    ``world``).
    """

    x: float
    y: float
    z: float
    a: float
    b: float = 0.0
    c: float = 0.0

    @property
    def rotation(self) -> np.ndarray:
        """(3, 3) float64: ``Rz(a) @ Rx(b) @ Ry(c)``."""
        return rotation_from_abc(self.a, self.b, self.c)

    @property
    def translation(self) -> np.ndarray:
        """(3,) float64 [m]."""
        return np.array([self.x, self.y, self.z])

    @property
    def approach(self) -> np.ndarray:
        """Unit (3,) direction of the approach motion: -z of the grasp frame."""
        return -self.rotation[:, 2]

    def to_matrix(self) -> np.ndarray:
        """Homogeneous transform (4, 4) float64 from the grasp frame to the reference frame."""
        return make_transform(self.rotation, self.translation)

    @classmethod
    def from_matrix(cls, transform: np.ndarray) -> "Pose":
        """Inverse of :meth:`to_matrix`; see :func:`abc_from_rotation` for the angle ranges."""
        transform = as_transform(transform, "pose matrix")
        a, b, c = abc_from_rotation(transform[:3, :3])
        x, y, z = (float(v) for v in transform[:3, 3])
        return cls(x, y, z, a, b, c)

    def quaternion(self) -> np.ndarray:
        """Orientation as a unit quaternion (4,) float64, scalar first (w, x, y, z)."""
        return quaternion_from_matrix(self.rotation)

    @classmethod
    def from_quaternion(cls, translation, quaternion) -> "Pose":
        """Pose from a translation (3,) [m] and a quaternion (w, x, y, z)."""
        return cls.from_matrix(make_transform(matrix_from_quaternion(quaternion), translation))

    def transformed(self, T_new_ref: np.ndarray) -> "Pose":
        """This pose expressed in another frame, given the transform from the current reference."""
        return Pose.from_matrix(np.asarray(T_new_ref, dtype=float) @ self.to_matrix())

    def to_dict(self) -> dict[str, float]:
        return {"x": self.x, "y": self.y, "z": self.z, "a": self.a, "b": self.b, "c": self.c}
