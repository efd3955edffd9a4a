"""A cell in another process or on another machine, over HTTP: serve any :class:`~binpick.cell.Cell`,
drive it with :class:`RemoteCell` (the learning loop, the benchmarks, a script).

Typical use: the robot's own computer runs ``serve_cell(MyRobotCell(...), host, port)`` beside its
controller; the training machine runs ``binpick learn --cell binpick.cell.remote:from_env`` with
``BINPICK_CELL_URL=http://robot:8765``.  Only the standard library and NumPy are used.

Routes (JSON bodies; arrays as base64 ``.npy`` bytes, poses as 4 x 4 lists, SI units, world frame):

- ``GET /describe`` -> ``{"gripper": Gripper fields, "bin": Bin fields with T_world_bin}``
- ``POST /reset`` ``{"seed", "count"}`` -> ``{"present": int | null}``
- ``POST /observe`` -> ``{"depth", "color" | null, "intrinsics", "T_world_cam"}``
- ``POST /execute`` ``{"T_world_grasp", "width", "primitive"}`` -> GraspOutcome fields
- ``GET /remaining`` -> ``{"remaining": int | null}``

A failure on the cell's side answers 500 with the error's one line; the client raises it as a
:class:`~binpick.errors.UsageError` naming the cell's address.
"""

from __future__ import annotations

import base64
import io
import json
import os
import urllib.error
import urllib.request
from dataclasses import asdict, fields
from http.server import BaseHTTPRequestHandler, HTTPServer

import numpy as np

from .. import config as config_io
from ..camera import Camera, Intrinsics
from ..errors import ConfigError, UsageError
from ..frame import RGBDFrame
from ..gripper import Gripper
from ..workspace import Bin
from .protocol import GraspCommand, GraspOutcome

__all__ = ["RemoteCell", "serve_cell", "cell_server", "from_env"]


def _encode(array: np.ndarray | None) -> str | None:
    if array is None:
        return None
    buffer = io.BytesIO()
    np.save(buffer, np.ascontiguousarray(array), allow_pickle=False)
    return base64.b64encode(buffer.getvalue()).decode()


def _decode(text: str | None) -> np.ndarray | None:
    if text is None:
        return None
    return np.load(io.BytesIO(base64.b64decode(text)), allow_pickle=False)


def _handle(cell, route: str, body: dict) -> dict:
    """The answer of ``cell`` to one request (see the module docstring)."""
    if route == "/describe":
        return {"gripper": config_io.to_dict(cell.gripper), "bin": config_io.to_dict(cell.bin)}
    if route == "/reset":
        try:
            present = cell.reset(body.get("seed"), body.get("count"))
        except TypeError:  # a cell that cannot choose the object count
            present = cell.reset(body.get("seed"))
        return {"present": present}
    if route == "/observe":
        frame = cell.observe()
        return {
            "depth": _encode(frame.depth),
            "color": _encode(frame.color),
            "intrinsics": config_io.to_dict(frame.camera.intrinsics),
            "T_world_cam": frame.camera.T_world_cam.tolist(),
        }
    if route == "/execute":
        outcome = cell.execute(GraspCommand(np.array(body["T_world_grasp"]), body["width"], body.get("primitive", 0)))
        return {**asdict(outcome), "collisions": list(outcome.collisions)}
    if route == "/remaining":
        return {"remaining": cell.remaining() if hasattr(cell, "remaining") else None}
    raise KeyError(route)


def cell_server(cell, host: str = "127.0.0.1", port: int = 8765) -> HTTPServer:
    """An HTTP server (not yet serving) for ``cell``; ``port=0`` picks a free one (``server_port``)."""

    class Handler(BaseHTTPRequestHandler):
        def _answer(self, status: int, payload: dict) -> None:
            data = json.dumps(payload, default=lambda o: o.tolist() if hasattr(o, "tolist") else str(o)).encode()
            self.send_response(status)
            self.send_header("Content-Type", "application/json")
            self.send_header("Content-Length", str(len(data)))
            self.end_headers()
            self.wfile.write(data)

        def _serve(self) -> None:
            length = int(self.headers.get("Content-Length") or 0)
            try:
                body = json.loads(self.rfile.read(length) or b"{}")
                self._answer(200, _handle(cell, self.path, body))
            except KeyError as error:
                self._answer(404, {"detail": f"no route or field {error}"})
            except Exception as error:  # the cell's failure goes back to the caller as one line
                self._answer(500, {"detail": f"{type(error).__name__}: {error}"})

        do_GET = do_POST = _serve

        def log_message(self, *args) -> None:  # one line per request is noise beside a robot
            pass

    return HTTPServer((host, port), Handler)


def serve_cell(cell, host: str = "127.0.0.1", port: int = 8765) -> None:
    """Serve ``cell`` until interrupted (see the module docstring)."""
    with cell_server(cell, host, port) as server:
        server.serve_forever()


class RemoteCell:
    """A :class:`~binpick.cell.Cell` served by :func:`serve_cell` at ``url``."""

    def __init__(self, url: str, timeout: float = 120.0):
        self.url, self.timeout = url.rstrip("/"), timeout
        described = self._call("GET", "/describe")
        self.gripper = config_io.from_dict(Gripper, described["gripper"], f"{url}/describe gripper")
        self.bin = config_io.from_dict(Bin, described["bin"], f"{url}/describe bin")

    def _call(self, method: str, route: str, body: dict | None = None) -> dict:
        data = json.dumps(body or {}).encode() if method == "POST" else None
        request = urllib.request.Request(self.url + route, data=data, method=method)
        request.add_header("Content-Type", "application/json")
        try:
            with urllib.request.urlopen(request, timeout=self.timeout) as response:
                return json.loads(response.read())
        except urllib.error.HTTPError as error:
            detail = json.loads(error.read() or b"{}").get("detail", error.reason)
            raise UsageError(f"the cell at {self.url} failed on {route}: {detail}") from None
        except (urllib.error.URLError, OSError) as error:
            raise UsageError(f"cannot reach the cell at {self.url} ({error}); is serve_cell running there?") from None

    def reset(self, seed: int | None = None, count: int | None = None) -> int | None:
        return self._call("POST", "/reset", {"seed": seed, "count": count})["present"]

    def observe(self) -> RGBDFrame:
        answer = self._call("POST", "/observe")
        intrinsics = config_io.from_dict(Intrinsics, answer["intrinsics"], f"{self.url}/observe intrinsics")
        camera = Camera(intrinsics, np.array(answer["T_world_cam"], dtype=float))
        return RGBDFrame(_decode(answer["depth"]), camera, _decode(answer["color"]))

    def execute(self, command: GraspCommand) -> GraspOutcome:
        answer = self._call(
            "POST",
            "/execute",
            {"T_world_grasp": command.T_world_grasp.tolist(), "width": command.width, "primitive": command.primitive},
        )
        known = {f.name for f in fields(GraspOutcome)}
        if not isinstance(answer, dict) or set(answer) - known:
            extra = sorted(set(answer) - known) if isinstance(answer, dict) else answer
            raise ConfigError(f"{self.url}/execute answered fields a grasp outcome does not have: {extra!r}")
        return GraspOutcome(**{**answer, "collisions": tuple(answer.get("collisions", ()))})

    def remaining(self) -> int | None:
        return self._call("GET", "/remaining")["remaining"]


def from_env() -> RemoteCell:
    """The cell at ``$BINPICK_CELL_URL`` (for ``binpick learn --cell binpick.cell.remote:from_env``)."""
    url = os.environ.get("BINPICK_CELL_URL")
    if not url:
        raise UsageError("set BINPICK_CELL_URL to the address of the cell's server (e.g. http://robot:8765)")
    return RemoteCell(url)
