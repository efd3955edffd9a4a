"""The hand-eye equation: the camera's pose from robot flange poses and the board's pose in each photo.

Two setups.  **Eye-to-hand**: the camera is fixed, the board is on the flange; the result is
``T_base_cam``, and ``T_flange_board`` is the same in every photo.  **Eye-in-hand**: the camera is
on the flange, the board is fixed; the result is ``T_flange_cam``, and ``T_base_board`` is the same
in every photo.  Each pose's residual is how far its own estimate of that constant lies from the
mean of all (millimetres and degrees): a photo or flange pose recorded wrong stands out.

OpenCV's five solvers (``cv2.calibrateHandEye``) are run and the one with the smallest residuals is
kept.  Pose sets that cannot determine the answer (too few poses, too little rotation, rotation
about one axis only) are refused before solving.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ..errors import ConfigError
from ..geometry import invert_transform, make_transform

__all__ = ["HandEyeResult", "solve_hand_eye", "check_pose_set", "SETUPS", "MIN_POSES", "MIN_ROTATION_DEG"]

SETUPS = ("eye-to-hand", "eye-in-hand")
MIN_POSES = 3
MIN_ROTATION_DEG = 10.0
"""Relative rotations smaller than this between two flange poses say too little about the camera."""
_METHODS = {
    "tsai": cv2.CALIB_HAND_EYE_TSAI,
    "park": cv2.CALIB_HAND_EYE_PARK,
    "horaud": cv2.CALIB_HAND_EYE_HORAUD,
    "andreff": cv2.CALIB_HAND_EYE_ANDREFF,
    "daniilidis": cv2.CALIB_HAND_EYE_DANIILIDIS,
}


@dataclass(frozen=True)
class HandEyeResult:
    """A solved calibration.

    Attributes
    ----------
    setup
        ``eye-to-hand`` or ``eye-in-hand``.
    T
        (4, 4) float64: ``T_base_cam`` (eye-to-hand) or ``T_flange_cam`` (eye-in-hand) [m].
    T_board
        (4, 4) float64: the board's mean pose in the flange (eye-to-hand) or in the base (eye-in-hand).
    translation_residuals_mm, rotation_residuals_deg
        (N,) float64 per pose: its estimate of ``T_board`` against the mean.
    method
        The OpenCV solver kept.
    """

    setup: str
    T: np.ndarray
    T_board: np.ndarray
    translation_residuals_mm: np.ndarray
    rotation_residuals_deg: np.ndarray
    method: str

    @property
    def name(self) -> str:
        """What :attr:`T` is: ``T_base_cam`` or ``T_flange_cam``."""
        return "T_base_cam" if self.setup == "eye-to-hand" else "T_flange_cam"


def solve_hand_eye(T_base_flange, T_cam_board, setup: str = "eye-to-hand") -> HandEyeResult:
    """Solve from N flange poses ``T_base_flange`` (N, 4, 4) and the board's poses in the
    matching photos ``T_cam_board`` (N, 4, 4), both [m]; see the module docstring."""
    if setup not in SETUPS:
        raise ConfigError(f"setup must be one of {SETUPS}, got {setup!r}")
    flange, board = np.asarray(T_base_flange, dtype=float), np.asarray(T_cam_board, dtype=float)
    if flange.shape != board.shape or flange.shape[1:] != (4, 4):
        raise ConfigError(f"{len(flange)} flange poses and {len(board)} board poses: one of each per photo")
    check_pose_set(flange)
    moving = flange if setup == "eye-in-hand" else np.array([invert_transform(T) for T in flange])
    best = None
    for method, flag in _METHODS.items():
        try:
            R, t = cv2.calibrateHandEye(
                moving[:, :3, :3], moving[:, :3, 3], board[:, :3, :3], board[:, :3, 3], method=flag
            )
        except cv2.error:
            continue  # this solver fails on this pose set; another will not
        if not (np.all(np.isfinite(R)) and np.all(np.isfinite(t))):
            continue
        X = make_transform(R, t.ravel())
        T_board, moved, turned = _spread([A @ X @ B for A, B in zip(moving, board)])
        score = float(np.sqrt(np.mean(moved**2)) + np.sqrt(np.mean(turned**2)))  # mm + deg
        if best is None or score < best[0]:
            best = (score, HandEyeResult(setup, X, T_board, moved, turned, method))
    if best is None:
        raise ConfigError("no hand-eye solver found a camera pose for these poses: check that photos and poses match")
    return best[1]


def check_pose_set(T_base_flange: np.ndarray, min_rotation_deg: float = MIN_ROTATION_DEG) -> None:
    """Refuse flange poses (N, 4, 4) that cannot determine a hand-eye calibration: fewer than
    :data:`MIN_POSES`, no two turned by ``min_rotation_deg`` against each other, or all turns
    about one axis (the camera's position along it is then unknown)."""
    if len(T_base_flange) < MIN_POSES:
        raise ConfigError(f"{len(T_base_flange)} poses: hand-eye calibration needs {MIN_POSES} at least (10 or more)")
    axes, largest = [], 0.0
    for i in range(len(T_base_flange)):
        for j in range(i + 1, len(T_base_flange)):
            rotvec = cv2.Rodrigues(T_base_flange[i, :3, :3].T @ T_base_flange[j, :3, :3])[0].ravel()
            angle = float(np.degrees(np.linalg.norm(rotvec)))
            largest = max(largest, angle)
            if angle >= min_rotation_deg:
                axes.append(rotvec / np.linalg.norm(rotvec))
    if not axes:
        raise ConfigError(
            f"the flange turns by {largest:.1f} deg at most between two poses; hand-eye calibration needs "
            f"turns of {min_rotation_deg:g} deg or more about two different axes: add tilted poses"
        )
    spread = np.linalg.svd(np.array(axes), compute_uv=False)
    if len(spread) < 2 or spread[1] / spread[0] < np.sin(np.radians(min_rotation_deg)):
        raise ConfigError(
            "the flange turns about one axis only between the poses: hand-eye calibration needs turns about "
            "two different axes (tilt the flange about another axis in some poses)"
        )


def _spread(transforms: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(mean (4, 4), (N,) distances [mm], (N,) angles [deg]) of transforms that should be equal."""
    stack = np.array(transforms)
    u, _, vt = np.linalg.svd(stack[:, :3, :3].sum(axis=0))
    mean_rotation = u @ np.diag([1.0, 1.0, np.linalg.det(u @ vt)]) @ vt  # the nearest rotation
    mean = make_transform(mean_rotation, stack[:, :3, 3].mean(axis=0))
    moved = 1e3 * np.linalg.norm(stack[:, :3, 3] - mean[:3, 3], axis=1)
    cosines = (np.einsum("ij,nij->n", mean_rotation, stack[:, :3, :3]) - 1.0) / 2.0
    turned = np.degrees(np.arccos(np.clip(cosines, -1.0, 1.0)))
    return mean, moved, turned
