"""A ChArUco board: its printable image, and its pose in a photo (OpenCV's aruco module).

The board frame is OpenCV's: the origin at the outer corner of the first square (the image's top
left when the board is printed upright), x along the columns, y along the rows, z into the board
(away from a camera that sees its face); lengths in metres.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ..camera import Intrinsics
from ..errors import ConfigError, FrameError

__all__ = ["CharucoBoard", "BoardView", "find_board", "MIN_CORNERS"]

MIN_CORNERS = 6
"""Fewer chessboard corners found in a photo leave its pose too uncertain: the photo is not used."""


@dataclass(frozen=True)
class CharucoBoard:
    """A ChArUco board as printed.

    Attributes
    ----------
    squares
        (columns, rows) of chessboard squares.
    square_length, marker_length
        Side of a square and of the ArUco marker inside a white square [m], as measured on the print.
    dictionary
        OpenCV's predefined ArUco dictionary, e.g. ``DICT_5X5_100``.
    """

    squares: tuple[int, int] = (7, 5)
    square_length: float = 0.03
    marker_length: float = 0.022
    dictionary: str = "DICT_5X5_100"

    def __post_init__(self) -> None:
        if len(self.squares) != 2 or min(self.squares) < 2:
            raise ConfigError(f"board squares must be (columns, rows), each at least 2, got {self.squares}")
        if not 0 < self.marker_length < self.square_length <= 1.0:
            raise ConfigError(
                f"board lengths must satisfy 0 < marker_length < square_length <= 1 m, got "
                f"{self.marker_length} and {self.square_length} (unit mm?)"
            )
        if not hasattr(cv2.aruco, self.dictionary):
            raise ConfigError(f"unknown ArUco dictionary {self.dictionary!r} (e.g. DICT_5X5_100, DICT_6X6_250)")
        object.__setattr__(self, "squares", tuple(int(n) for n in self.squares))

    @property
    def size(self) -> tuple[float, float]:
        """(width, height) of the chessboard area [m]."""
        return self.squares[0] * self.square_length, self.squares[1] * self.square_length

    def opencv(self) -> cv2.aruco.CharucoBoard:
        dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, self.dictionary))
        return cv2.aruco.CharucoBoard(self.squares, self.square_length, self.marker_length, dictionary)

    def image(self, pixels_per_square: int = 100) -> np.ndarray:
        """(rows * p, columns * p) uint8 grey image of the board, without margin (print it at scale)."""
        columns, rows = self.squares
        size = (columns * pixels_per_square, rows * pixels_per_square)
        return self.opencv().generateImage(size, marginSize=0, borderBits=1)


@dataclass(frozen=True)
class BoardView:
    """The board as one photo shows it.

    Attributes
    ----------
    T_cam_board
        (4, 4) float64 pose of the board frame in the camera's (OpenCV: x right, y down, z forward).
    corners
        Chessboard corners found.
    reprojection_px
        RMS distance between the found corners and the board projected at ``T_cam_board`` [px].
    """

    T_cam_board: np.ndarray
    corners: int
    reprojection_px: float


def find_board(image: np.ndarray, intrinsics: Intrinsics, board: CharucoBoard, name: str = "image") -> BoardView:
    """The board's pose in a (H, W) or (H, W, 3) uint8 photo (RGB) taken with ``intrinsics`` (no
    distortion: undistort first); FrameError when the photo does not fit the camera or shows fewer
    than :data:`MIN_CORNERS` corners."""
    if image.shape[:2] != intrinsics.shape:
        raise FrameError(
            f"{name} is {image.shape[1]}x{image.shape[0]}, the intrinsics {intrinsics.width}x{intrinsics.height}"
        )
    grey = image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_RGB2GRAY)
    opencv_board = board.opencv()
    corners, ids, _, _ = cv2.aruco.CharucoDetector(opencv_board).detectBoard(grey)
    found = 0 if ids is None else len(ids)
    if found < MIN_CORNERS:
        raise FrameError(
            f"{name}: {found} board corners found, {MIN_CORNERS} needed (is the board in view, lit, and "
            f"the one described: {board.squares[0]}x{board.squares[1]} squares, {board.dictionary}?)"
        )
    object_points, image_points = opencv_board.matchImagePoints(corners, ids)
    flat = object_points.reshape(-1, 3)[:, :2] - object_points.reshape(-1, 3)[:, :2].mean(axis=0)
    if np.linalg.svd(flat, compute_uv=False)[1] < 0.5 * board.square_length:
        raise FrameError(f"{name}: the {found} board corners found lie along one line: the board's pose is unknown")
    K, no_distortion = intrinsics.K, np.zeros(5)
    ok, rvec, tvec = cv2.solvePnP(object_points, image_points, K, no_distortion, flags=cv2.SOLVEPNP_IPPE)
    if not ok:
        raise FrameError(f"{name}: the board's pose could not be solved from its {found} corners")
    rvec, tvec = cv2.solvePnPRefineLM(object_points, image_points, K, no_distortion, rvec, tvec)
    projected, _ = cv2.projectPoints(object_points, rvec, tvec, K, no_distortion)
    rms = float(np.sqrt(np.mean(np.sum((projected.reshape(-1, 2) - image_points.reshape(-1, 2)) ** 2, axis=1))))
    if not (np.all(np.isfinite(tvec)) and np.isfinite(rms)):
        raise FrameError(f"{name}: the board's pose could not be solved from its {found} corners")
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = cv2.Rodrigues(rvec)[0], tvec.ravel()
    return BoardView(T, found, rms)
