"""A cell in another process or on another machine, over HTTP: serve any :class:`~binpick.cell.Cell`,
drive it with :class:`RemoteCell` (the learning loop, the benchmarks, a script).

Typical use: the robot's own computer runs ``serve_cell(MyRobotCell(...), host, port)`` beside its
controller; the training machine runs ``binpick learn --cell binpick.cell.remote:from_env`` with
``BINPICK_CELL_URL=http://robot:8765``.  Both sides hold the same shared secret in
``$BINPICK_CELL_TOKEN`` (or a file named by ``$BINPICK_CELL_TOKEN_FILE``, see :mod:`binpick.auth`):
the server is not made without one, and every request carries it.  The server speaks plain HTTP:
across a network put TLS in front of it (a reverse proxy).  It refuses a grasp outside the bin's
box (:func:`check_command`) before the cell moves.  Only the standard library and NumPy are used.

Routes (JSON bodies; arrays as base64 ``.npy`` bytes, poses as 4 x 4 lists, SI units, world frame):

- ``GET /describe`` -> ``{"gripper": Gripper fields, "bin": Bin fields with T_world_bin}``
- ``POST /reset`` ``{"seed", "count"}`` -> ``{"present": int | null}``
- ``POST /observe`` -> ``{"depth", "color" | null, "intrinsics", "T_world_cam"}``
- ``POST /execute`` ``{"T_world_grasp", "width", "primitive"}`` -> GraspOutcome fields
- ``GET /remaining`` -> ``{"remaining": int | null}``

A refused command answers 400, a missing or wrong token 401, a body over 1 MB 413, a failure on
the cell's side 500, each with the error's one line; the client raises it as a
:class:`~binpick.errors.UsageError` naming the cell's address.
"""

from __future__ import annotations

import base64
import io
import json
import os
import queue
import threading
import urllib.error
import urllib.request
import warnings
from concurrent.futures import Future
from dataclasses import asdict, fields
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import numpy as np

from .. import config as config_io
from ..auth import bearer, is_loopback, token_from_env, token_matches
from ..camera import Camera, Intrinsics
from ..errors import BinpickError, ConfigError, UsageError
from ..frame import RGBDFrame
from ..geometry import as_transform, invert_transform
from ..gripper import Gripper
from ..workspace import Bin
from .protocol import GraspCommand, GraspOutcome

__all__ = ["RemoteCell", "serve_cell", "cell_server", "check_command", "from_env", "TOKEN_VARIABLE", "CellServer"]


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
        command = GraspCommand(
            np.array(body["T_world_grasp"], dtype=float), float(body["width"]), body.get("primitive", 0)
        )
        check_command(cell, command)
        outcome = cell.execute(command)
        return {**asdict(outcome), "collisions": list(outcome.collisions)}
    if route == "/remaining":
        return {"remaining": cell.remaining() if hasattr(cell, "remaining") else None}
    raise KeyError(route)


TOKEN_VARIABLE = "BINPICK_CELL_TOKEN"
"""The shared secret of a remote cell: this variable, or a file named by ``BINPICK_CELL_TOKEN_FILE``."""
SOCKET_TIMEOUT_S = 30.0
"""A connection that sends nothing for this long is closed (an idle client must not hold the cell)."""
MAX_BODY_BYTES = 1_000_000
"""The largest request body: a command is a few hundred bytes."""
REACH_MARGIN_M = 0.05
"""How far beyond the bin's outer walls (and above its rim, times ten) a grasp may lie."""


def check_command(cell, command: GraspCommand) -> None:
    """Refuse a command the cell must not move to: a pose outside the bin's box, an impossible width.

    The box is the bin's outer footprint grown by :data:`REACH_MARGIN_M`, from 2 cm below its floor
    to ten margins above its rim, in the ``bin`` frame; a width must lie in [0, max_stroke].
    """
    T_bin_grasp = invert_transform(cell.bin.T_world_bin) @ as_transform(command.T_world_grasp, "T_world_grasp")
    x, y, z = T_bin_grasp[:3, 3]
    half = np.array(cell.bin.inner_size) / 2 + cell.bin.wall_thickness + REACH_MARGIN_M
    if abs(x) > half[0] or abs(y) > half[1] or not -0.02 <= z <= cell.bin.wall_height + 10 * REACH_MARGIN_M:
        raise UsageError(
            f"refused: the grasp at ({x:.3f}, {y:.3f}, {z:.3f}) m in the bin frame lies outside the bin's "
            f"box (|x| <= {half[0]:.3f}, |y| <= {half[1]:.3f}, -0.02 <= z <= "
            f"{cell.bin.wall_height + 10 * REACH_MARGIN_M:.3f} m)"
        )
    if not (np.isfinite(command.width) and 0 <= command.width <= cell.gripper.max_stroke + 1e-6):
        raise UsageError(f"refused: width {command.width} m is not in [0, {cell.gripper.max_stroke}] m")


def cell_server(cell, host: str = "127.0.0.1", port: int = 8765, token: str | None = None) -> "CellServer":
    """An HTTP server (not yet serving) for ``cell``; ``port=0`` picks a free one (``server_port``).

    Every request needs ``token`` (else ``$BINPICK_CELL_TOKEN`` or the file named by
    ``$BINPICK_CELL_TOKEN_FILE``): without one the server is not made.  Requests are read on their
    own threads, with :data:`SOCKET_TIMEOUT_S`, and reach the cell one at a time on the thread
    that serves (:class:`CellServer`).
    """
    token = token if token is not None else token_from_env(TOKEN_VARIABLE)
    if not token:
        raise UsageError(
            f"a remote cell moves a robot: set {TOKEN_VARIABLE} (or {TOKEN_VARIABLE}_FILE) to a shared secret "
            "of at least 16 characters, and the same on the machine that drives it"
        )
    if not is_loopback(host):
        warnings.warn(
            f"the cell listens on {host!r}, beyond this machine, in plain HTTP: put TLS in front (a reverse proxy)",
            stacklevel=2,
        )

    class Handler(_CellHandler):
        timeout = SOCKET_TIMEOUT_S

        def _reply(self, body: dict) -> dict:
            if not token_matches(self.headers.get("Authorization"), token):
                raise PermissionError("missing or wrong token: send 'Authorization: Bearer TOKEN'")
            return self.server.on_cell_thread(lambda: _handle(cell, self.path, body))

    return CellServer((host, port), Handler)


class CellServer(ThreadingHTTPServer):
    """Reads requests on threads of their own and runs the cell's work, one call at a time, on the
    thread that called :meth:`serve_forever` (a simulator renders only on the thread that made its
    GL context; a robot driver is rarely thread-safe)."""

    daemon_threads = True

    def __init__(self, address, handler):
        super().__init__(address, handler)
        self._calls: queue.Queue = queue.Queue()

    def on_cell_thread(self, work):
        """``work()``'s result (or exception), run on the serving thread."""
        done: Future = Future()
        self._calls.put((work, done))
        return done.result()

    def serve_forever(self, poll_interval: float = 0.5) -> None:
        listener = threading.Thread(target=super().serve_forever, args=(poll_interval,), daemon=True)
        listener.start()
        try:
            while listener.is_alive():
                try:
                    work, done = self._calls.get(timeout=poll_interval)
                except queue.Empty:
                    continue
                try:
                    done.set_result(work())
                except Exception as error:  # goes back to the request's thread
                    done.set_exception(error)
        finally:
            self.shutdown()


class _CellHandler(BaseHTTPRequestHandler):
    def _answer(self, status: int, payload: dict) -> None:
        data = json.dumps(payload, default=lambda o: o.tolist() if hasattr(o, "tolist") else str(o)).encode()
        self.send_response(status)
        self.send_header("Content-Type", "application/json")
        self.send_header("Content-Length", str(len(data)))
        self.end_headers()
        self.wfile.write(data)

    def _serve(self) -> None:
        length = int(self.headers.get("Content-Length") or 0)
        if length > MAX_BODY_BYTES:
            self.close_connection = True
            return self._answer(413, {"detail": f"request body over {MAX_BODY_BYTES} bytes"})
        try:
            body = json.loads(self.rfile.read(length) or b"{}")
            self._answer(200, self._reply(body))
        except PermissionError as error:
            self._answer(401, {"detail": str(error)})
        except KeyError as error:
            self._answer(404, {"detail": f"no route or field {error}"})
        except (BinpickError, ValueError, TypeError) as error:  # a command the cell refuses
            self._answer(400, {"detail": f"{type(error).__name__}: {error}"})
        except Exception as error:  # the cell's failure goes back to the caller as one line
            self._answer(500, {"detail": f"{type(error).__name__}: {error}"})

    do_GET = do_POST = _serve

    def log_message(self, *args) -> None:  # one line per request is noise beside a robot
        pass


def serve_cell(cell, host: str = "127.0.0.1", port: int = 8765, token: str | None = None) -> None:
    """Serve ``cell`` until interrupted (see the module docstring and :func:`cell_server`)."""
    with cell_server(cell, host, port, token) as server:
        server.serve_forever()


class RemoteCell:
    """A :class:`~binpick.cell.Cell` served by :func:`serve_cell` at ``url``."""

    def __init__(self, url: str, timeout: float = 120.0, token: str | None = None):
        self.url, self.timeout = url.rstrip("/"), timeout
        self.token = token if token is not None else token_from_env(TOKEN_VARIABLE)
        described = self._call("GET", "/describe")
        self.gripper = config_io.from_dict(Gripper, described["gripper"], f"{url}/describe gripper")
        self.bin = config_io.from_dict(Bin, described["bin"], f"{url}/describe bin")

    def _call(self, method: str, route: str, body: dict | None = None) -> dict:
        data = json.dumps(body or {}).encode() if method == "POST" else None
        request = urllib.request.Request(self.url + route, data=data, method=method)
        request.add_header("Content-Type", "application/json")
        for name, value in bearer(self.token).items() if self.token else ():
            request.add_header(name, value)
        try:
            with urllib.request.urlopen(request, timeout=self.timeout) as response:
                return json.loads(response.read())
        except urllib.error.HTTPError as error:
            detail = json.loads(error.read() or b"{}").get("detail", error.reason)
            if error.code == 401:
                detail += f" (set {TOKEN_VARIABLE} or {TOKEN_VARIABLE}_FILE to the cell's token)"
            raise UsageError(f"the cell at {self.url} refused {route}: {detail}") from None
        except TimeoutError:
            raise UsageError(f"the cell at {self.url} did not answer {route} within {self.timeout:g} s") from None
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
