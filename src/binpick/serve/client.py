"""A small client of the planning service on the standard library and NumPy (no extra needed).

>>> client = PlanClient("http://127.0.0.1:8765")                        # doctest: +SKIP
>>> plan = client.plan_files("depth.png", "mm", "intrinsics.json", color="color.png",
...                          pose="T_world_cam.json", bin="bin.json", session="cell-1")
>>> client.outcome("cell-1", success=False)                             # avoided next time

Errors the service reports come back as :class:`binpick.errors.ServiceError` with its one-line
reason; an unreachable server says so in one line too.
"""

from __future__ import annotations

import base64
import io
import json
import os
import urllib.error
import urllib.request
import uuid
from pathlib import Path

import numpy as np

from .. import config as config_io
from ..camera.files import read_camera_file
from ..errors import ServiceError
from ..frame import DEPTH_FORMATS, read_depth, read_pose
from ..gripper.presets import is_preset_name

__all__ = ["PlanClient", "array_request", "plan_request", "upload_request"]


class PlanClient:
    """Talks to ``binpick serve`` at ``url`` (with ``token`` when the server wants one)."""

    def __init__(self, url: str, token: str | None = None, timeout: float = 60.0):
        self.url, self.token, self.timeout = url.rstrip("/"), token, timeout

    def health(self) -> dict:
        return self._call("GET", "/health")

    def info(self) -> dict:
        return self._call("GET", "/info")

    def plan(self, request: dict) -> dict:
        """The plan JSON for a request body (see :class:`binpick.serve.schema.PlanRequest`)."""
        return self._call("POST", "/plan", request)

    def plan_files(self, depth, depth_unit, intrinsics, **options) -> dict:
        """The plan for a frame on disk, given as ``binpick plan`` takes it (see :func:`plan_request`):
        sent as an upload (the images as files, no base64), or as the JSON body to a server that
        has no ``/plan/upload`` (before 0.4)."""
        request, files = upload_request(depth, depth_unit, intrinsics, **options)
        try:
            return self.plan_upload(request, files)
        except ServiceError as error:
            if error.status != 404:  # only an unknown route; /plan/upload answers no other 404
                raise
        return self.plan(plan_request(depth, depth_unit, intrinsics, **options))

    def plan_upload(self, request: dict, files: dict[str, bytes]) -> dict:
        """The plan for a request whose images' data are empty and whose image files' bytes are in
        ``files`` (``depth``, ``color``): ``POST /plan/upload``, a multipart body without base64
        (see :func:`upload_request`)."""
        chunks, content_type = _multipart({"request": json.dumps(request)}, files)
        return self._call("POST", "/plan/upload", raw=chunks, content_type=content_type)

    def plan_arrays(self, depth, depth_unit, intrinsics, color=None, **options) -> dict:
        """The plan for a frame as a camera driver holds it, in memory (see :func:`array_request`):
        uploaded as ``.npy`` files, so neither side encodes or decodes an image."""
        return self.plan_upload(*array_request(depth, depth_unit, intrinsics, color, **options))

    def outcome(self, session: str, success: bool, rank: int = 0) -> dict:
        """Report how grasp ``rank`` of the session's last plan went."""
        return self._call("POST", "/outcome", {"session": session, "rank": rank, "success": bool(success)})

    def _call(
        self, method: str, route: str, body: dict | None = None, raw: list[bytes] | None = None, content_type=None
    ) -> dict:
        """``raw``: the body's pieces, sent one after another (a large body is never copied into one)."""
        data = json.dumps(body).encode() if body is not None else raw
        request = urllib.request.Request(self.url + route, data=data, method=method)
        request.add_header("Content-Type", content_type or "application/json")
        if raw is not None:
            request.add_header("Content-Length", str(sum(len(chunk) for chunk in raw)))
        if self.token:
            request.add_header("Authorization", f"Bearer {self.token}")
        try:
            with urllib.request.urlopen(request, timeout=self.timeout) as response:
                return json.loads(response.read())
        except urllib.error.HTTPError as error:
            raise ServiceError(f"{self.url}{route}: {error.code}: {_detail(error)}", error.code) from None
        except (urllib.error.URLError, OSError) as error:
            reason = getattr(error, "reason", error)
            raise ServiceError(
                f"{self.url}: cannot reach the planning service ({reason}); is binpick serve running?"
            ) from None


def _detail(error: urllib.error.HTTPError) -> str:
    try:
        return str(json.loads(error.read()).get("detail", error.reason))
    except ValueError:
        return str(error.reason)


def _multipart(fields: dict[str, str], files: dict[str, bytes]) -> tuple[list[bytes], str]:
    """(the pieces of a multipart/form-data body of text ``fields`` and ``files``, its content type)."""
    boundary = uuid.uuid4().hex
    parts = [
        f'--{boundary}\r\nContent-Disposition: form-data; name="{name}"\r\n\r\n{value}\r\n'.encode()
        for name, value in fields.items()
    ]
    for name, data in files.items():
        head = f'--{boundary}\r\nContent-Disposition: form-data; name="{name}"; filename="{name}"\r\n'
        parts += [f"{head}Content-Type: application/octet-stream\r\n\r\n".encode(), data, b"\r\n"]
    parts.append(f"--{boundary}--\r\n".encode())
    return parts, f"multipart/form-data; boundary={boundary}"


def _format(path: str | os.PathLike) -> str:
    """An image file's format as the request names it: its suffix, lower case."""
    return Path(path).suffix.lower().lstrip(".")


def _read(path: str | os.PathLike) -> tuple[str, bytes]:
    """(format, bytes) of an image file."""
    path = Path(path)
    if not path.is_file():
        raise ServiceError(f"{path}: no such file (check the path)")
    return _format(path), path.read_bytes()


def _encoded(path: str | os.PathLike) -> dict:
    kind, data = _read(path)
    return {"format": kind, "data": base64.b64encode(data).decode()}


def upload_request(depth, depth_unit, intrinsics, color=None, **options) -> tuple[dict, dict[str, bytes]]:
    """(the request, the image files' bytes) of ``POST /plan/upload`` for a frame on disk (arguments
    as :func:`plan_request`): the images' ``data`` empty, their bytes sent as they are."""
    request = plan_request(depth, depth_unit, intrinsics, **options, embed=False)
    files = {"depth": _read(depth)[1]}
    if color is not None:
        kind, files["color"] = _read(color)
        request["color"] = {"format": kind, "data": ""}
    return request, files


def array_request(depth, depth_unit, intrinsics, color=None, **options) -> tuple[dict, dict[str, bytes]]:
    """(the request, the image files' bytes) of ``POST /plan/upload`` for arrays in memory: ``depth``
    (H, W) in ``depth_unit`` (``"m"`` for float metres, ``"mm"`` or a scale for integers), ``color``
    (H, W, 3) uint8 RGB or None, ``intrinsics`` a :class:`binpick.camera.Intrinsics` or its dict;
    ``options`` as :func:`plan_request`'s, but ``pose`` a (4, 4) T_world_cam, ``bin`` and
    ``gripper`` dicts (or a preset's name).  The arrays go as ``.npy`` files."""
    request = {"depth": {"format": "npy", "data": ""}, "depth_unit": depth_unit, "mode": "6dof", "grasps": 5}
    request["intrinsics"] = intrinsics if isinstance(intrinsics, dict) else config_io.to_dict(intrinsics)
    files = {"depth": _npy(depth)}
    if color is not None:
        request["color"], files["color"] = {"format": "npy", "data": ""}, _npy(color)
    for key, value in options.items():
        request[key] = value.tolist() if hasattr(value, "tolist") else value
    return request, files


def _npy(array) -> bytes:
    buffer = io.BytesIO()
    np.save(buffer, np.ascontiguousarray(array), allow_pickle=False)
    return buffer.getvalue()


def plan_request(
    depth,
    depth_unit,
    intrinsics,
    color=None,
    pose=None,
    bin=None,
    gripper=None,
    mode="6dof",
    grasps=5,
    session=None,
    fallback=False,
    lateral="model-based",
    embed=True,
) -> dict:
    """A ``POST /plan`` body from files: depth (``.png``/``.npy``/...), intrinsics (JSON or 3 x 3
    text), colour, pose (JSON or 4 x 4 text), bin (JSON) and gripper (JSON or a preset's name), read
    as ``binpick plan`` reads them (``embed`` False: the depth's data left empty, for an upload)."""
    depth_path = Path(depth)
    if depth_path.suffix.lower() not in DEPTH_FORMATS:
        raise ServiceError(f"{depth_path}: unsupported depth file type (use {', '.join(DEPTH_FORMATS)})")
    camera = read_camera_file(intrinsics, read_depth(depth_path).shape)  # any camera format, sent as ours
    depth_unit = depth_unit if depth_unit is not None else camera.depth_unit
    if depth_unit is None:
        raise ServiceError(f"{depth_path}: no depth unit: give one, or a depth_unit key in the camera JSON")
    request = {
        "depth": _encoded(depth_path) if embed else {"format": _format(depth_path), "data": ""},
        "depth_unit": depth_unit,
        "mode": mode,
        "grasps": grasps,
        "fallback": fallback,
        "lateral": lateral,
        "intrinsics": config_io.to_dict(camera.intrinsics),
    }
    if color is not None:
        request["color"] = _encoded(color)
    if pose is not None:
        request["pose"] = read_pose(pose).tolist()
    if bin is not None:
        request["bin"] = json.loads(Path(bin).read_text())
    if gripper is not None:  # a preset's name goes as it is: the server knows the presets
        request["gripper"] = gripper if is_preset_name(gripper) else json.loads(Path(gripper).read_text())
    if session is not None:
        request["session"] = session
    return request
