"""``binpick calibrate``: hand-eye calibration from photos of a ChArUco board and the flange poses.

Writes ``hand_eye.json`` (the camera's pose, the residual of every photo, the photos left out and
why) and, for a fixed camera given its pose in the bin's world (``--pose``, as ``setup`` wrote it),
``base_pose.json``: ``T_base_world`` for ``binpick plan --base-pose``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from .. import config
from ..errors import BinpickError, FrameError, UsageError
from .output import emit, progress

__all__ = ["register"]

OUTLIER_MM = 2.0
"""A photo whose residual is over this and three times the median is named in a warning."""


def register(subparsers) -> None:
    from ..handeye.solve import SETUPS

    calibrate = subparsers.add_parser(
        "calibrate", help="hand-eye calibration from ChArUco photos and flange poses: write T_base_cam"
    )
    calibrate.add_argument(
        "--poses", required=True, help="the flange pose of each photo: JSON or CSV (docs/conventions.md)"
    )
    calibrate.add_argument(
        "--intrinsics", required=True, help="the camera's intrinsics (any format plan reads; undistorted photos)"
    )
    calibrate.add_argument(
        "--board", help="JSON of the board's fields (default: 7 x 5 squares of 30 mm, 22 mm markers, DICT_5X5_100)"
    )
    calibrate.add_argument(
        "--setup", choices=SETUPS, default="eye-to-hand", help="camera fixed (default) or on the flange"
    )
    calibrate.add_argument(
        "--pose", help="eye-to-hand: the camera's pose in the bin's world (setup's pose.json): write base_pose.json too"
    )
    calibrate.add_argument(
        "--out", default="binpick-calibration", help="folder for hand_eye.json (default binpick-calibration)"
    )
    calibrate.add_argument("--json", action="store_true", help="print one JSON object")
    calibrate.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    from ..frame import read_intrinsics, read_pose
    from ..handeye import CharucoBoard, solve_hand_eye
    from ..handeye.poses import read_flange_poses

    if args.pose and args.setup != "eye-to-hand":
        raise UsageError("--pose places a fixed camera: it goes with --setup eye-to-hand only")
    board = config.load(CharucoBoard, args.board) if args.board else CharucoBoard()
    poses = read_flange_poses(args.poses)
    intrinsics = read_intrinsics(args.intrinsics, _photo_shape(poses))
    flange, views, report = _board_views(poses, intrinsics, board, progress(args))
    result = solve_hand_eye(flange, [view.T_cam_board for view in views], args.setup)
    for row, moved, turned in zip(report["photos"], result.translation_residuals_mm, result.rotation_residuals_deg):
        row.update(translation_residual_mm=round(float(moved), 3), rotation_residual_deg=round(float(turned), 4))
    report.update(_summary(result, board, intrinsics))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "hand_eye.json").write_text(json.dumps(report, indent=2) + "\n")
    if args.pose:
        T_base_world = result.T @ np.linalg.inv(read_pose(args.pose))
        (out / "base_pose.json").write_text(json.dumps({"T_base_world": T_base_world.tolist()}, indent=2) + "\n")
    text = (
        f"{result.name} from {len(views)} photos ({result.method}): residuals median "
        f"{report['median_translation_residual_mm']:.2f} mm / {report['median_rotation_residual_deg']:.3f} deg; "
        f"wrote {out / 'hand_eye.json'}" + (f" and {out / 'base_pose.json'}" if args.pose else "")
    )
    emit(args, report, "\n".join([*report["warnings"], text]))
    return 0


def _board_views(poses, intrinsics, board, log):
    """The flange poses and board views of the photos that show the board; the report's photo rows."""
    from ..handeye import find_board

    flange, views, report = [], [], {"photos": [], "skipped": [], "warnings": []}
    for photo, T_base_flange in poses:
        try:
            view = find_board(_read_photo(photo), intrinsics, board, str(photo))
        except BinpickError as error:
            report["skipped"].append({"photo": str(photo), "reason": str(error)})
            log(f"left out {photo}: {error}")
            continue
        flange.append(T_base_flange)
        views.append(view)
        report["photos"].append({"photo": str(photo), "corners": view.corners, "reprojection_px": view.reprojection_px})
    if not views:
        raise FrameError(f"the board was found in none of the {len(poses)} photos: {report['skipped'][0]['reason']}")
    return np.array(flange), views, report


def _photo_shape(poses) -> tuple[int, int] | None:
    """(H, W) of the first photo that can be read (a 3 x 3 intrinsics matrix takes its size), else None."""
    for photo, _ in poses:
        try:
            return _read_photo(photo).shape
        except FrameError:
            continue
    return None


def _read_photo(path: Path) -> np.ndarray:
    import cv2

    if not path.is_file():
        raise FrameError(f"{path}: no such photo")
    image = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    if image is None:
        raise FrameError(f"{path}: not a readable image")
    return image


def _summary(result, board, intrinsics) -> dict:
    moved, turned = result.translation_residuals_mm, result.rotation_residuals_deg
    median = float(np.median(moved))
    outliers = [i for i, m in enumerate(moved) if m > max(OUTLIER_MM, 3 * median)]
    warnings = [
        f"photo {i + 1}: residual {moved[i]:.1f} mm (median {median:.2f}): check its flange pose" for i in outliers
    ]
    if len(moved) < 10:
        warnings.append(f"{len(moved)} photos: 10 or more from varied tilts give a calibration to about a millimetre")
    return {
        "setup": result.setup,
        result.name: result.T.tolist(),
        ("T_flange_board" if result.setup == "eye-to-hand" else "T_base_board"): result.T_board.tolist(),
        "method": result.method,
        "median_translation_residual_mm": median,
        "median_rotation_residual_deg": float(np.median(turned)),
        "board": config.to_dict(board),
        "intrinsics": config.to_dict(intrinsics),
        "warnings": warnings,
    }
