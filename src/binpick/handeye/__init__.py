"""Hand-eye calibration: where the camera is in the robot's base frame (or on its flange).

:mod:`~binpick.handeye.board` (a ChArUco board: its image, finding it in a photo, its pose in the
camera) and :mod:`~binpick.handeye.solve` (the hand-eye equation from flange poses and board poses,
residuals per pose, degenerate pose sets refused).  ``binpick calibrate`` wires them to files.
"""

from .board import BoardView, CharucoBoard, find_board
from .solve import HandEyeResult, solve_hand_eye

__all__ = ["CharucoBoard", "BoardView", "find_board", "HandEyeResult", "solve_hand_eye"]
