"""The robot's flange pose at each calibration photo, from the file a robot script writes.

Two formats, photos named relative to the file's folder, poses of the flange in the robot's base
frame, metres:

- JSON: ``{"poses": [{"photo": "01.png", "T_base_flange": 4x4}, ...]}``;
- CSV with a header: ``photo,x,y,z,qx,qy,qz,qw`` (the quaternion in ROS's order, x y z w).
"""

from __future__ import annotations

import csv
import json
import os
from pathlib import Path

import numpy as np

from ..errors import FrameError, MissingFileError
from ..geometry import as_transform, make_transform, matrix_from_quaternion

__all__ = ["read_flange_poses", "CSV_COLUMNS"]

CSV_COLUMNS = ("photo", "x", "y", "z", "qx", "qy", "qz", "qw")


def read_flange_poses(path: str | os.PathLike) -> list[tuple[Path, np.ndarray]]:
    """(photo path, T_base_flange (4, 4) float64) for each photo listed in ``path``; errors name the row."""
    path = Path(path)
    if not path.is_file():
        raise MissingFileError(f"{path}: no such flange pose file (check the path)")
    rows = _csv_rows(path) if path.suffix.lower() == ".csv" else _json_rows(path)
    poses = []
    for number, (photo, matrix) in enumerate(rows, start=1):
        try:
            poses.append((path.parent / photo, as_transform(matrix, f"{path}: pose {number} ({photo})")))
        except (TypeError, ValueError) as error:
            raise FrameError(str(error)) from None
    if not poses:
        raise FrameError(f"{path}: lists no photo")
    return poses


def _json_rows(path: Path):
    try:
        data = json.loads(path.read_text())
        return [(str(entry["photo"]), entry["T_base_flange"]) for entry in data["poses"]]
    except (ValueError, KeyError, TypeError) as error:
        raise FrameError(
            f'{path}: not a flange pose file ({error}); expected {{"poses": [{{"photo", "T_base_flange"}}, ...]}}'
        ) from None


def _csv_rows(path: Path):
    with open(path, newline="") as handle:
        reader = csv.DictReader(handle)
        missing = sorted(set(CSV_COLUMNS) - set(reader.fieldnames or ()))
        if missing:
            raise FrameError(f"{path}: the header lacks {missing}; expected {','.join(CSV_COLUMNS)}")
        rows = []
        for number, row in enumerate(reader, start=2):
            try:
                x, y, z, qx, qy, qz, qw = (float(row[name]) for name in CSV_COLUMNS[1:])
                rows.append((row["photo"], make_transform(matrix_from_quaternion([qw, qx, qy, qz]), [x, y, z])))
            except (TypeError, ValueError) as error:
                raise FrameError(f"{path}: line {number}: {error}") from None
    return rows
