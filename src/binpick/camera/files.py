"""Camera intrinsics files in the formats that cameras and tools write.

=====================================  ==========================================================
format                                 recognised by
=====================================  ==========================================================
binpick JSON                           ``.json`` with width, height and fx, fy, cx, cy (or a 3 x 3
                                       ``K``), optionally ``depth_unit`` (``mm``, ``0.1mm``, ...)
Open3D PinholeCameraIntrinsic JSON     ``.json`` with width, height and ``intrinsic_matrix``
                                       (9 numbers, column-major, as Open3D writes it)
ROS CameraInfo YAML                    ``.yaml``/``.yml``: ``camera_calibration_parsers`` files
                                       (image_width, image_height, camera_matrix.data) or a
                                       CameraInfo message (width, height, k or K)
autolab CameraIntrinsics JSON          ``.intr`` (or ``.json`` with ``_fx``): ``_fx``, ``_fy``,
                                       ``_cx``, ``_cy``, ``_width``, ``_height`` (Berkeley
                                       autolab_core, as the Dex-Net and GQ-CNN datasets ship it)
MATLAB meta.mat                        ``.mat`` with ``intrinsic_matrix`` (3 x 3) and optionally
                                       ``factor_depth`` (counts per metre, the depth unit; YCB-Video
                                       and GraspNet-1Billion style); needs SciPy; the size comes
                                       from the image
3x3 text matrix                        anything else: nine numbers; the size comes from the image
=====================================  ==========================================================

All lengths of the result are pixels.  Distortion coefficients, where a file has them, are not
used: give registered, rectified images (what RGBD cameras' aligned streams are).
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import FrameError, MissingFileError
from .camera import Intrinsics

__all__ = ["CameraFile", "read_camera_file", "read_json_object", "intrinsics_from_dict", "CAMERA_FORMATS"]

CAMERA_FORMATS = (
    "binpick JSON",
    "Open3D PinholeCameraIntrinsic JSON",
    "ROS CameraInfo YAML",
    "3x3 text matrix",
    "autolab CameraIntrinsics JSON",
    "MATLAB meta.mat",
)


def intrinsics_from_dict(data: dict, name: str = "intrinsics") -> Intrinsics:
    """Intrinsics from our JSON object: width, height [px] and fx, fy, cx, cy [px] (or a 3 x 3 ``K``)."""
    try:
        if "K" in data:
            return Intrinsics.from_matrix(data["K"], data["width"], data["height"])
        return Intrinsics(
            int(data["width"]),
            int(data["height"]),
            float(data["fx"]),
            float(data["fy"]),
            float(data["cx"]),
            float(data["cy"]),
        )
    except KeyError as error:
        raise FrameError(f"{name}: missing key {error}; need width, height and fx, fy, cx, cy (or K)") from None
    except (TypeError, ValueError) as error:  # null, text or a nested value where a number belongs
        raise FrameError(f"{name}: width, height, fx, fy, cx, cy must be numbers ({error})") from None


@dataclass(frozen=True)
class CameraFile:
    """What an intrinsics file said: the intrinsics, which format it was, and the depth unit if it names one."""

    intrinsics: Intrinsics
    format: str
    depth_unit: str | float | None = None


def read_camera_file(path: str | os.PathLike, image_shape: tuple[int, int] | None = None) -> CameraFile:
    """Read an intrinsics file of any of :data:`CAMERA_FORMATS` (``image_shape`` (H, W) gives a text
    matrix its size); errors name the file and what it lacks."""
    path = Path(path)
    if not path.is_file():
        raise MissingFileError(f"{path}: no such intrinsics file (check the path)")
    suffix = path.suffix.lower()
    if suffix in (".json", ".intr"):
        return _from_json(read_json_object(path), str(path))
    if suffix in (".yaml", ".yml"):
        return _from_ros_yaml(path)
    if image_shape is None:
        what = "a MATLAB .mat" if suffix == ".mat" else "a 3x3 text matrix"
        raise FrameError(f"{path}: {what} has no image size; pass the image shape")
    if suffix == ".mat":
        return _from_matlab(path, image_shape)
    return CameraFile(Intrinsics.from_matrix(_text_matrix(path), image_shape[1], image_shape[0]), CAMERA_FORMATS[3])


def read_json_object(path: Path) -> dict:
    """The JSON object in ``path``; a FrameError naming the file when it is not one."""
    try:
        data = json.loads(path.read_text())
    except ValueError as error:  # JSONDecodeError, or bytes that are not UTF-8 text at all
        raise FrameError(f"{path}: not valid JSON ({error})") from None
    if not isinstance(data, dict):
        raise FrameError(f"{path}: expected a JSON object")
    return data


def _from_json(data: dict, name: str) -> CameraFile:
    if "_fx" in data:  # autolab_core: the attributes of its CameraIntrinsics, underscores and all
        return CameraFile(_from_autolab(data, name), CAMERA_FORMATS[4])
    if "intrinsic_matrix" in data:  # Open3D: column-major [fx, 0, 0, 0, fy, 0, cx, cy, 1]
        matrix = _matrix(data["intrinsic_matrix"], name, "intrinsic_matrix").reshape(3, 3).T
        return CameraFile(_sized(matrix, data, "width", "height", name), CAMERA_FORMATS[1])
    return CameraFile(intrinsics_from_dict(data, name), CAMERA_FORMATS[0], data.get("depth_unit"))


def _from_autolab(data: dict, name: str) -> Intrinsics:
    try:
        values = {key: data["_" + key] for key in ("width", "height", "fx", "fy", "cx", "cy")}
    except KeyError as error:
        raise FrameError(
            f"{name}: missing key {error}; autolab .intr files have _fx, _fy, _cx, _cy, _width, _height"
        ) from None
    if data.get("_skew") not in (None, 0, 0.0):
        raise FrameError(f"{name}: _skew is {data['_skew']}; only cameras without skew are supported")
    return intrinsics_from_dict(values, name)


def _from_matlab(path: Path, image_shape: tuple[int, int]) -> CameraFile:
    try:
        from scipy.io import loadmat
        from scipy.io.matlab import MatReadError
    except ImportError:
        raise FrameError(f"{path}: reading MATLAB .mat files needs SciPy (pip install scipy)") from None
    try:
        data = loadmat(str(path))
    except (MatReadError, ValueError, TypeError, OSError, NotImplementedError) as error:  # v7.3 (HDF5) too
        raise FrameError(f"{path}: not a readable MATLAB .mat file ({error})") from None
    if "intrinsic_matrix" not in data:
        names = sorted(key for key in data if not key.startswith("__"))
        raise FrameError(f"{path}: no 'intrinsic_matrix' in the .mat file (it holds {names})")
    matrix = _matrix(data["intrinsic_matrix"], str(path), "intrinsic_matrix").reshape(3, 3)
    factor = data.get("factor_depth")
    unit = None if factor is None else 1.0 / float(np.asarray(factor, dtype=float).ravel()[0])
    return CameraFile(Intrinsics.from_matrix(matrix, image_shape[1], image_shape[0]), CAMERA_FORMATS[5], unit)


def _from_ros_yaml(path: Path) -> CameraFile:
    try:
        import yaml
    except ImportError:  # pragma: no cover - PyYAML is a core dependency
        raise FrameError(f"{path}: reading ROS YAML needs PyYAML (pip install pyyaml)") from None
    try:
        data = yaml.safe_load(path.read_text())
    except (yaml.YAMLError, ValueError) as error:
        raise FrameError(f"{path}: not valid YAML ({' '.join(str(error).split())})") from None
    if not isinstance(data, dict):
        raise FrameError(f"{path}: expected a YAML mapping (a ROS CameraInfo)")
    name = str(path)
    if "camera_matrix" in data:  # camera_calibration_parsers
        matrix = data["camera_matrix"].get("data") if isinstance(data["camera_matrix"], dict) else None
        return CameraFile(
            _sized(
                _matrix(matrix, name, "camera_matrix.data").reshape(3, 3), data, "image_width", "image_height", name
            ),
            CAMERA_FORMATS[2],
        )
    key = "k" if "k" in data else "K"  # a CameraInfo message: ROS 2 spells it k, ROS 1 K
    return CameraFile(
        _sized(_matrix(data.get(key), name, key).reshape(3, 3), data, "width", "height", name), CAMERA_FORMATS[2]
    )


def _matrix(values, name: str, key: str) -> np.ndarray:
    try:
        matrix = np.asarray(values, dtype=float).ravel()
    except (TypeError, ValueError):
        raise FrameError(f"{name}: {key} must be 9 numbers, got {values!r}") from None
    if values is None or matrix.size != 9:
        raise FrameError(f"{name}: {key} must be 9 numbers, got {values!r}")
    return matrix


def _sized(matrix: np.ndarray, data: dict, width_key: str, height_key: str, name: str) -> Intrinsics:
    try:
        width, height = int(data[width_key]), int(data[height_key])
    except KeyError as error:
        raise FrameError(f"{name}: missing key {error} (the image size)") from None
    except (TypeError, ValueError):
        raise FrameError(f"{name}: {width_key} and {height_key} must be whole numbers") from None
    return Intrinsics.from_matrix(matrix, width, height)


def _text_matrix(path: Path) -> np.ndarray:
    try:
        values = np.array(path.read_text().split(), dtype=float)
    except ValueError:
        raise FrameError(f"{path}: expected 3x3 numbers separated by white space") from None
    if values.size != 9:
        raise FrameError(f"{path}: expected 9 numbers, found {values.size}")
    return values.reshape(3, 3)
