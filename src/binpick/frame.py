"""An RGBD frame (depth, optional colour, calibrated camera) and reading one from files.

Supported files
---------------
depth
    16-bit PNG (``.png``), ``.npy``, or ``.npz`` (array ``depth``, or the only array), (H, W) or
    (H, W, 1).  The unit is always given by the caller (see :func:`binpick.camera.depth_scale`).
colour
    PNG or JPEG, 8-bit RGB (read with OpenCV and converted from BGR), registered to the depth; one
    of another resolution with the same aspect ratio is resized to the depth's (a
    :class:`FrameWarning` says so).
intrinsics
    JSON ``{"width": 640, "height": 480, "fx": .., "fy": .., "cx": .., "cy": ..}`` or
    ``{"width": .., "height": .., "K": [[fx,0,cx],[0,fy,cy],[0,0,1]]}``; or a text file holding a
    3x3 matrix (width and height then come from the depth image).
camera pose
    JSON ``{"T_world_cam": [[...4 rows...]]}`` or a text file holding a 4x4 camera-to-world matrix.
"""

from __future__ import annotations

import io
import os
import warnings
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from .camera import Camera, Intrinsics, depth_to_metres
from .camera.files import read_json_object
from .errors import ConfigError, FrameError, MissingFileError
from .geometry import as_transform

__all__ = [
    "RGBDFrame",
    "load_frame",
    "assemble_frame",
    "read_depth",
    "read_color",
    "read_intrinsics",
    "read_pose",
    "read_transform",
    "decode_depth",
    "decode_color",
    "pose_from_matrix",
    "DEPTH_FORMATS",
    "FrameWarning",
    "image_header_shape",
    "check_image_header",
    "MAX_PIXELS",
]

MAX_PIXELS = 4096 * 4096
"""The most pixels a depth or colour image may have (what the largest depth sensors give, with room)."""


class FrameWarning(UserWarning):
    """Something of a frame that was mended to be usable (a colour image resized, ...): planned with,
    but the user should know (the plan JSON's ``warnings`` lists it)."""


@dataclass(frozen=True, eq=False)
class RGBDFrame:
    """One camera frame.

    Attributes
    ----------
    depth
        (H, W) float32 depth [m] along the optical axis; NaN where the sensor gave nothing.
    camera
        The calibrated camera (intrinsics of size W x H and ``T_world_cam``).
    color
        (H, W, 3) uint8 RGB registered to ``depth``, or None.
    warnings
        What was mended when the frame was read (a colour image resized, ...), one phrase each;
        the planner passes them on in its result's ``warnings``.
    """

    depth: np.ndarray
    camera: Camera
    color: np.ndarray | None = None
    warnings: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.depth.ndim != 2 or self.depth.dtype != np.float32:
            raise ConfigError(f"depth must be (H, W) float32 metres, got {self.depth.dtype} {self.depth.shape}")
        self.camera.check_image(self.depth, "depth")
        if self.color is not None:
            if self.color.ndim != 3 or self.color.shape[2] != 3 or self.color.dtype != np.uint8:
                raise ConfigError(f"color must be (H, W, 3) uint8 RGB, got {self.color.dtype} {self.color.shape}")
            self.camera.check_image(self.color, "color")

    @property
    def valid_fraction(self) -> float:
        """Share of pixels with a depth measurement."""
        return float(np.isfinite(self.depth).mean())


def _read_text_matrix(path: Path, shape: tuple[int, int]) -> np.ndarray:
    try:
        values = np.array(path.read_text().split(), dtype=float)
    except ValueError:
        raise FrameError(f"{path}: expected {shape[0]}x{shape[1]} numbers separated by white space") from None
    if values.size != shape[0] * shape[1]:
        raise FrameError(f"{path}: expected {shape[0] * shape[1]} numbers, found {values.size}")
    return values.reshape(shape)


def _existing(path: str | os.PathLike, what: str) -> Path:
    path = Path(path)
    if not path.is_file():
        raise MissingFileError(f"{path}: no such {what} file (check the path)")
    return path


def read_depth(path: str | os.PathLike) -> np.ndarray:
    """Raw depth array (H, W) in the file's own unit and dtype (no conversion)."""
    path = _existing(path, "depth")
    return decode_depth(path.read_bytes(), path.suffix, str(path))


DEPTH_FORMATS = (".png", ".tif", ".tiff", ".npy", ".npz")
"""File types a depth image may come in (16-bit PNG/TIFF in counts, or NumPy arrays)."""


def decode_depth(data: bytes, suffix: str, name: str = "depth") -> np.ndarray:
    """Raw depth array (H, W) from the bytes of a depth file of type ``suffix`` (``.png``, ``.npy``,
    ...); ``name`` says in errors where the bytes came from."""
    suffix = suffix.lower() if suffix.startswith(".") else "." + suffix.lower()
    if suffix in (".npy", ".npz"):
        depth = _decode_array(data, suffix, name)
    elif suffix in (".png", ".tif", ".tiff"):
        depth = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED) if data else None
        if depth is None:
            raise FrameError(f"{name}: could not be read as an image")
        if depth.ndim == 3:
            raise FrameError(f"{name}: depth image has {depth.shape[2]} channels; expected one (16-bit PNG)")
        if depth.dtype == np.uint8:
            raise FrameError(f"{name}: 8-bit image; depth needs 16-bit PNG (or .npy/.npz float metres)")
    else:
        raise FrameError(f"{name}: unsupported depth file type {suffix!r} (use .png, .npy or .npz)")
    if depth.ndim == 3 and depth.shape[2] == 1:  # (H, W, 1), as some tools save a one-channel image
        depth = depth[..., 0]
    if depth.ndim != 2:
        raise FrameError(f"{name}: depth must be 2-D, got shape {depth.shape}")
    return depth


def image_header_shape(data: bytes, suffix: str) -> tuple[int, int] | None:
    """(rows, columns) of an image file's bytes read from its header alone (PNG's IHDR, a ``.npy``
    header, a JPEG's start-of-frame), without decoding it; None where the header does not say."""
    suffix = suffix.lower() if suffix.startswith(".") else "." + suffix.lower()
    if data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) >= 24:
        return int.from_bytes(data[20:24], "big"), int.from_bytes(data[16:20], "big")
    if suffix == ".npy" or data[:6] == b"\x93NUMPY":
        try:
            stream = io.BytesIO(data)
            version = np.lib.format.read_magic(stream)
            read = np.lib.format.read_array_header_1_0 if version == (1, 0) else np.lib.format.read_array_header_2_0
            shape = read(stream)[0]
        except (ValueError, OSError, EOFError):
            return None
        return (int(shape[0]), int(shape[1])) if len(shape) >= 2 else None
    if data[:2] == b"\xff\xd8":
        return _jpeg_shape(data)
    return None


def _jpeg_shape(data: bytes) -> tuple[int, int] | None:
    """(rows, columns) from a JPEG's first start-of-frame marker."""
    at = 2
    while at + 9 < len(data) and data[at] == 0xFF:
        marker, length = data[at + 1], int.from_bytes(data[at + 2 : at + 4], "big")
        if marker in (0xC0, 0xC1, 0xC2):
            return int.from_bytes(data[at + 5 : at + 7], "big"), int.from_bytes(data[at + 7 : at + 9], "big")
        at += 2 + length
    return None


def check_image_header(data: bytes, suffix: str, name: str, expected: tuple[int, int] | None = None) -> None:
    """Refuse, before decoding, an image whose header names more than :data:`MAX_PIXELS` pixels or
    (``expected`` (rows, columns) given) another size than the camera's; unknown headers pass."""
    shape = image_header_shape(data, suffix)
    if shape is None:
        return
    if shape[0] * shape[1] > MAX_PIXELS:
        raise FrameError(
            f"{name}: {shape[1]}x{shape[0]} pixels is more than any depth sensor gives ({MAX_PIXELS} at most)"
        )
    if expected is not None and tuple(shape) != tuple(expected):
        raise FrameError(f"{name} is {shape[1]}x{shape[0]}, but the camera intrinsics are {expected[1]}x{expected[0]}")


def _decode_array(data: bytes, suffix: str, name: str) -> np.ndarray:
    try:
        loaded = np.load(io.BytesIO(data), allow_pickle=False)
    except (ValueError, OSError, EOFError) as error:
        raise FrameError(f"{name}: not a NumPy {suffix} file ({error})") from None
    if suffix == ".npy":
        return loaded
    with loaded as archive:
        names = list(archive.keys())
        if "depth" in names:
            return archive["depth"]
        if len(names) == 1:
            return archive[names[0]]
    raise FrameError(f"{name}: holds arrays {names}; name the depth array 'depth'")


def read_color(path: str | os.PathLike) -> np.ndarray:
    """(H, W, 3) uint8 RGB from a PNG, JPEG or ``.npy`` file."""
    path = _existing(path, "colour")
    return decode_color(path.read_bytes(), str(path))


def decode_color(data: bytes, name: str = "colour") -> np.ndarray:
    """(H, W, 3) uint8 RGB from the bytes of a PNG or JPEG file, or of a ``.npy`` file holding that
    array (RGB, as a camera driver gives it: nothing to decode); ``name`` says where they came from."""
    if data[:6] == b"\x93NUMPY":
        return _color_array(_decode_array(data, ".npy", name), name)
    image = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED) if data else None
    if image is None:
        raise FrameError(f"{name}: could not be read as a colour image")
    if image.dtype != np.uint8:  # a colour camera gives 8 bits; 16 are a depth or IR image
        raise FrameError(f"{name}: a {8 * image.itemsize}-bit image, not 8-bit colour (is it the depth image?)")
    if image.ndim == 2 or image.shape[2] == 1:
        raise FrameError(f"{name}: a grey (one-channel) image, not colour; leave the colour image out instead")
    return cv2.cvtColor(image, cv2.COLOR_BGRA2RGB if image.shape[2] == 4 else cv2.COLOR_BGR2RGB)


def _color_array(image: np.ndarray, name: str) -> np.ndarray:
    """A colour array checked: (H, W, 3) uint8, RGB."""
    if image.dtype != np.uint8 or image.ndim != 3 or image.shape[2] != 3:
        raise FrameError(f"{name}: a {image.dtype} array of shape {image.shape}, not (H, W, 3) uint8 RGB colour")
    return np.ascontiguousarray(image)


def read_intrinsics(path: str | os.PathLike, image_shape: tuple[int, int] | None = None) -> Intrinsics:
    """Intrinsics from a file of any format of :mod:`binpick.camera.files` (a 3 x 3 text matrix takes
    its size from ``image_shape`` = (H, W))."""
    from .camera.files import read_camera_file

    return read_camera_file(path, image_shape).intrinsics


def pose_from_matrix(matrix, name: str = "pose") -> np.ndarray:
    """T_world_cam (4, 4) float64 from a nested list or array, checked to be a rigid transform."""
    try:
        return as_transform(matrix, f"{name}: T_world_cam")
    except (TypeError, ValueError) as error:
        raise FrameError(str(error)) from None


def read_pose(path: str | os.PathLike) -> np.ndarray:
    """T_world_cam (4, 4) from JSON (key ``T_world_cam``) or a 4x4 text matrix (camera to world)."""
    return read_transform(path, "T_world_cam", "camera pose", "camera-to-world")


def read_transform(path: str | os.PathLike, key: str, what: str, meaning: str) -> np.ndarray:
    """A rigid transform (4, 4) from JSON (under ``key``) or a 4x4 text matrix; errors name ``what``
    the file holds and the ``meaning`` of the matrix (``camera-to-world``...)."""
    path = _existing(path, what)
    if path.suffix.lower() == ".json":
        data = read_json_object(path)
        if key not in data:
            raise FrameError(f"{path}: missing key {key!r} (a 4x4 {meaning} matrix)")
        matrix = data[key]
    else:
        matrix = _read_text_matrix(path, (4, 4))
    try:
        return as_transform(matrix, f"{path}: {key}")
    except (TypeError, ValueError) as error:
        raise FrameError(str(error)) from None


def load_frame(
    depth_path: str | os.PathLike,
    intrinsics_path: str | os.PathLike,
    depth_unit: str | float | None = None,
    color_path: str | os.PathLike | None = None,
    pose_path: str | os.PathLike | None = None,
) -> RGBDFrame:
    """Read an RGBD frame from files (see the module docstring for the formats).

    Without ``pose_path`` the world frame is the camera frame; without ``depth_unit`` the camera
    JSON's ``depth_unit`` is used (there is no default).  Errors name the offending file.
    """
    from .camera.files import read_camera_file

    raw = read_depth(depth_path)
    camera_file = read_camera_file(intrinsics_path, raw.shape)
    intrinsics = camera_file.intrinsics
    depth_unit = depth_unit if depth_unit is not None else camera_file.depth_unit
    if depth_unit is None:
        raise FrameError(
            f"{depth_path}: no depth unit: give one (--depth-unit mm, 0.1mm, m, ...) or put a depth_unit key "
            f"in the camera JSON ({camera_file.format} {intrinsics_path} has none)"
        )
    T_world_cam = read_pose(pose_path) if pose_path is not None else np.eye(4)
    color = read_color(color_path) if color_path is not None else None
    return assemble_frame(raw, intrinsics, depth_unit, T_world_cam, color, str(depth_path), str(color_path))


def assemble_frame(
    raw_depth: np.ndarray,
    intrinsics: Intrinsics,
    depth_unit: str | float,
    T_world_cam: np.ndarray | None = None,
    color: np.ndarray | None = None,
    depth_name: str = "depth",
    color_name: str = "colour",
) -> RGBDFrame:
    """An RGBD frame from decoded parts: raw depth (H, W) in ``depth_unit``, (H, W, 3) uint8 colour
    or None, and the camera pose T_world_cam (4, 4) (None: world = camera).  Checks that the unit
    is plausible and that the images fit the intrinsics; errors name ``depth_name`` / ``color_name``."""
    try:
        depth = depth_to_metres(raw_depth, depth_unit)
    except ValueError as error:
        raise type(error)(f"{depth_name}: {error}") from None
    camera = Camera(intrinsics, np.eye(4) if T_world_cam is None else T_world_cam)
    camera.check_image(depth, f"depth {depth_name}")
    mended = []
    if color is not None:
        color = _color_at_depth_size(color, depth.shape, color_name, mended)
        camera.check_image(color, f"colour {color_name}")
    for message in mended:
        warnings.warn(message, FrameWarning, stacklevel=2)
    return RGBDFrame(depth, camera, color, tuple(mended))


def _color_at_depth_size(color: np.ndarray, shape: tuple[int, int], name: str, mended: list[str]) -> np.ndarray:
    """``color`` (h, w, 3) uint8 resized to the depth's ``shape`` (H, W) when only its resolution
    differs (same aspect ratio within 1 %, e.g. a 1280 x 960 colour stream beside 640 x 480 depth;
    a phrase saying so is appended to ``mended``); unchanged otherwise (the caller's size check
    then names the mismatch)."""
    if color.ndim != 3 or color.shape[:2] == tuple(shape):
        return color
    rows, cols = color.shape[:2]
    if abs(rows * shape[1] - cols * shape[0]) > 0.01 * rows * shape[1]:
        return color
    mended.append(
        f"colour {name} is {cols}x{rows}, the depth {shape[1]}x{shape[0]}: resized to the depth's "
        "(assumed registered to it, as aligned RGBD streams are)"
    )
    shrinking = rows > shape[0]
    return cv2.resize(color, (shape[1], shape[0]), interpolation=cv2.INTER_AREA if shrinking else cv2.INTER_LINEAR)
