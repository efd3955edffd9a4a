"""The planning service without HTTP: warm planners, sessions that remember failures, admission.

One :class:`PlanningService` holds one reward model (loaded and warmed once), a small cache of
planners (one per gripper, bin, mode and grasp count asked for), and sessions: a session is one
cell's sequence of plans and reported outcomes, planned by the benchmark's policy
(:class:`binpick.planner.policy.PlannerPolicy`: after a failure one of the best five, the failures
since the last success avoided).  A session belongs to the client (its address) that opened it:
another client naming it reaches a session of its own.  Sessions live in this process's memory
only: a restart forgets them, and beyond ``max_sessions`` the least recently used is forgotten.
Plans run one at a time (the network uses every core); at most ``max_queue`` requests wait, a
request beyond that is refused with :class:`Overloaded`.
"""

from __future__ import annotations

import base64
import binascii
import threading
from collections import OrderedDict
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass, field

import numpy as np

from .. import __version__
from .. import config as config_io
from ..auth import is_loopback
from ..camera.files import intrinsics_from_dict
from ..cell import GraspCommand, GraspOutcome
from ..errors import BinpickError, ConfigError, FrameError
from ..frame import RGBDFrame, assemble_frame, check_image_header, decode_color, decode_depth, pose_from_matrix
from ..gripper import Gripper
from ..gripper.presets import gripper_preset
from ..planner import Planner, PlannerConfig, plan_report
from ..pretrained import DEFAULT_MODEL
from ..workspace import Bin

__all__ = ["ServeConfig", "PlanningService", "Overloaded", "UnknownSession", "Abandoned", "TOKEN_VARIABLE"]

TOKEN_VARIABLE = "BINPICK_TOKEN"
"""The service's token when ``--token-file`` is not given: this variable, or a file named by ``BINPICK_TOKEN_FILE``."""


@dataclass(frozen=True)
class ServeConfig:
    """Settings of ``binpick serve``."""

    host: str = "127.0.0.1"
    """Address to listen on; the default answers this machine only."""
    port: int = 8765
    model: str = DEFAULT_MODEL
    """Checkpoint folder, shipped model or ``heuristic``."""
    backend: str = "auto"
    token: str | None = None
    """When set, every request but ``GET /health`` needs ``Authorization: Bearer TOKEN``."""
    max_queue: int = 8
    """Requests that may wait while one plans; more are answered 503."""
    max_request_mb: float = 32.0
    """Larger request bodies are answered 413."""
    max_sessions: int = 256
    """Sessions kept (the least recently used is forgotten first)."""
    max_planners: int = 8
    """Planners kept warm (one per gripper, bin, mode and grasp count)."""
    max_bin_m2: float = 1.0
    """Bins with a larger inner floor are refused (planning time grows with the area; a 5 x 5 m
    bin took over a minute)."""
    max_wait_s: float = 60.0
    """A request that waits longer for its turn to plan is answered 503."""
    threads: int | None = None
    """ONNX Runtime's threads for the model (None: every core; 1: one core, e.g. a service per cell)."""
    read_timeout_s: float = 30.0
    """A request body that stops arriving for this long is answered 408 and its connection closed."""

    def __post_init__(self) -> None:
        if not 0 < self.port < 65536:
            raise ConfigError(f"port must lie in 1..65535, got {self.port}")
        if self.max_queue < 0 or self.max_sessions < 1 or self.max_planners < 1 or not self.max_request_mb > 0:
            raise ConfigError("max_queue must be >= 0, max_sessions and max_planners >= 1, max_request_mb > 0")
        if not (self.max_bin_m2 > 0 and self.max_wait_s > 0 and self.read_timeout_s > 0):
            raise ConfigError("max_bin_m2, max_wait_s and read_timeout_s must be positive")
        if self.token is not None and not self.token:
            raise ConfigError("the token must not be empty")
        if self.token is None and not is_loopback(self.host):
            raise ConfigError(
                f"serving on {self.host!r} without a token lets anyone on the network plan: set {TOKEN_VARIABLE} "
                f"(or {TOKEN_VARIABLE}_FILE, --token-file), and put TLS in front (a reverse proxy)"
            )


class Overloaded(BinpickError):
    """More requests are waiting than ``ServeConfig.max_queue`` allows (HTTP 503)."""


class Abandoned(BinpickError):
    """The client went away while its request waited for its turn (nobody reads the answer: 499)."""


class UnknownSession(BinpickError):
    """An outcome for a session that has no plan (never planned, or forgotten) (HTTP 404)."""


@dataclass
class _Session:
    history: list = field(default_factory=list)
    """(GraspCommand, GraspOutcome) of every reported outcome, oldest first."""
    rng: np.random.Generator = field(default_factory=lambda: np.random.default_rng(0))
    last: object | None = None
    """The PlanResult of the session's latest plan."""


class PlanningService:
    """See the module docstring; ``log`` gets one line per event worth knowing."""

    def __init__(self, config: ServeConfig = ServeConfig(), log=print):
        from ..model.backend import load_reward_model

        self.config = config
        self.log = log
        self.model = load_reward_model(config.model, config.backend, threads=config.threads)
        self._planners: OrderedDict[str, Planner] = OrderedDict()
        self._sessions: OrderedDict[tuple[str, str], _Session] = OrderedDict()
        """By (client address, session name)."""
        self._state_lock = threading.Lock()  # the caches and the waiting count
        self._plan_lock = threading.Lock()  # one plan at a time
        self._waiting = 0

    def warm_up(self) -> float:
        """Plan once on a synthetic bin so that kernels are compiled and caches filled; returns ms."""
        from ..camera import Camera, D435_640x480, look_at
        from ..synthetic import SyntheticScene

        scene = SyntheticScene.random(np.random.default_rng(0), 8)
        frame = scene.render(Camera(D435_640x480, look_at((0.0, 0.0, 0.45), (0.0, 0.0, 0.0))))
        if self.model.card.inputs.channels == 1:
            frame = RGBDFrame(frame.depth, frame.camera, None)
        result = self._planner(Gripper(), scene.bin, PlannerConfig()).plan(frame)
        return result.timing_ms["overall"]

    def info(self) -> dict:
        """Versions and the model card."""
        from ..info import package_versions, provenance

        return {
            "binpick": __version__,
            "provenance": provenance(),
            "model": str(self.config.model),
            "packages": package_versions(),
            "model_card": config_io.to_dict(self.model.card),
        }

    def plan(self, request, client: str = "", abandoned=lambda: False, files: dict | None = None) -> dict:
        """The plan JSON (as ``binpick plan --json``) for a :class:`~binpick.serve.schema.PlanRequest`;
        ``files``: the images' bytes by name (``depth``, ``color``) where they came as files of an
        upload instead of base64 in the request.

        Admission comes first: with ``max_queue`` requests waiting, the answer is 503 before the
        images are decoded; a bin over ``max_bin_m2`` is refused before it is planned; a request
        that waits for the planner longer than ``max_wait_s`` is answered 503 (its client has
        likely given up); one whose client went away while it waited (``abandoned()`` true when its
        turn comes) is not planned (:class:`Abandoned`)."""
        with self._queued():
            frame = _frame(request, files or {})
            gripper = _gripper(request.gripper)
            bin = config_io.from_dict(Bin, request.bin, "bin") if request.bin else Bin()
            self._check_area(bin)
            settings = PlannerConfig(
                mode=request.mode, grasps=request.grasps, fallback=request.fallback, lateral_policy=request.lateral
            )
            planner = self._planner(gripper, bin, settings)
            with self._turn():
                if abandoned():
                    self.log("a request whose client went away while it waited was not planned")
                    raise Abandoned("the client went away before its turn to plan")
                if request.session is None:
                    result = planner.plan(frame)
                else:
                    result = self._plan_in_session((client, request.session), planner, frame)
        base = pose_from_matrix(request.base_pose, "base_pose") if request.base_pose is not None else None
        return {**plan_report(result, planner, self.config.model, base), "session": request.session}

    def _check_area(self, bin: Bin) -> None:
        area = float(np.prod(bin.inner_size))
        if area > self.config.max_bin_m2:
            raise ConfigError(
                f"bin: inner area {area:.2f} m^2 is over this service's {self.config.max_bin_m2:g} m^2 "
                "(binpick serve --max-bin-m2; planning time grows with the area)"
            )

    def outcome(self, request, client: str = "") -> dict:
        """Record how grasp ``rank`` of the session's last plan went (an :class:`OutcomeRequest`);
        ``client`` (its address) must be the one that planned in it."""
        with self._state_lock:
            session = self._sessions.get((client, request.session))
        if session is None or session.last is None:
            raise UnknownSession(
                f"session {request.session!r} of this client has no plan to report on (plan in it first)"
            )
        if request.rank >= len(session.last.grasps):
            raise UnknownSession(f"the last plan of session {request.session!r} has no grasp of rank {request.rank}")
        grasp = session.last.grasps[request.rank]
        command = GraspCommand(grasp.T_world_grasp, grasp.width, grasp.primitive)
        session.history.append((command, GraspOutcome(reward=int(request.success), final_width=0.0)))
        return {"session": request.session, "failures_since_success": _failures_since_success(session.history)}

    def _plan_in_session(self, name: tuple[str, str], planner: Planner, frame: RGBDFrame):
        from ..planner.policy import PlannerPolicy

        with self._state_lock:
            session = self._sessions.pop(name, None) or _Session()
            self._sessions[name] = session  # most recently used last
            while len(self._sessions) > self.config.max_sessions:
                self._sessions.popitem(last=False)
        policy = PlannerPolicy(planner, session.rng)
        policy(frame, session.history)
        session.last = policy.last
        return policy.last

    def _planner(self, gripper: Gripper, bin: Bin, settings: PlannerConfig) -> Planner:
        """A warm planner for these settings (built on first use, the least recently used dropped)."""
        key = config_io.dumps({"gripper": gripper, "bin": bin, "settings": settings})
        with self._state_lock:
            planner = self._planners.pop(key, None)
        if planner is None:
            planner = Planner(self.model, gripper, bin, settings)
        with self._state_lock:
            self._planners[key] = planner
            while len(self._planners) > self.config.max_planners:
                self._planners.popitem(last=False)
        return planner

    @contextmanager
    def _queued(self):
        """Count this request as waiting, or raise Overloaded when ``max_queue`` already wait."""
        with self._state_lock:
            if self._waiting > self.config.max_queue:
                raise Overloaded(f"{self._waiting} requests are waiting already; try again shortly")
            self._waiting += 1
        try:
            yield
        finally:
            with self._state_lock:
                self._waiting -= 1

    @contextmanager
    def _turn(self):
        """Hold the plan lock, or raise Overloaded after ``max_wait_s`` without it."""
        if not self._plan_lock.acquire(timeout=self.config.max_wait_s):
            raise Overloaded(f"no turn to plan within {self.config.max_wait_s:g} s; try again shortly")
        try:
            yield
        finally:
            self._plan_lock.release()


def _failures_since_success(history: list) -> int:
    count = 0
    for _, outcome in reversed(history):
        if outcome.reward:
            break
        count += 1
    return count


_HEADER_CHARS = 4096
"""Base64 characters decoded first (3 KB): a PNG's or ``.npy``'s header says its size, so that a
small request claiming a huge image is refused before the rest is decoded (a JPEG whose size comes
later is checked after the whole decoding, as before)."""


def _decoded(image, name: str, chars: int | None = None) -> bytes:
    """The bytes of a request's base64 image (the first ``chars`` characters' only, when given)."""
    data = image.data if chars is None else image.data[: chars - chars % 4]
    try:
        return base64.b64decode(data, validate=True)
    except (binascii.Error, ValueError):
        raise FrameError(f"{name}: data is not base64") from None


_DECODER = ThreadPoolExecutor(max_workers=2, thread_name_prefix="binpick-decode")
"""Decodes a request's colour image while its depth image is decoded (OpenCV releases the GIL)."""


def _frame(request, files: dict) -> RGBDFrame:
    """The request's RGBD frame, checked as ``binpick plan`` checks files; the images' sizes are
    read from their headers and checked before anything is decoded (a small file can hold a huge
    image).  ``files``: images that came as bytes (an upload), by name."""
    intrinsics = intrinsics_from_dict(request.intrinsics, "intrinsics")
    depth_bytes = _image_bytes(request.depth, "depth", files.get("depth"), intrinsics.shape)
    color = None
    if request.color is not None:
        color_bytes = _image_bytes(request.color, "color", files.get("color"))  # another size is resized
        color = _DECODER.submit(decode_color, color_bytes, "color")
    elif files.get("color") is not None:
        raise FrameError("color: a file was sent but the request names no color image (give its format)")
    raw = decode_depth(depth_bytes, request.depth.format, "depth")
    pose = pose_from_matrix(request.pose, "pose") if request.pose is not None else None
    color = color.result() if color is not None else None
    return assemble_frame(raw, intrinsics, request.depth_unit, pose, color, "depth", "color")


def _image_bytes(image, name: str, sent: bytes | None, expected: tuple[int, int] | None = None) -> bytes:
    """An image's file bytes: the uploaded ones, or its base64 decoded (its header checked on the
    first characters before the rest is decoded)."""
    if sent is not None:
        if image.data:
            raise FrameError(f"{name}: sent both as a file and as base64 data; leave its data empty")
        check_image_header(sent, image.format, name, expected)
        return sent
    check_image_header(_decoded(image, name, _HEADER_CHARS), image.format, name, expected)
    data = _decoded(image, name)
    check_image_header(data, image.format, name, expected)
    return data


def _gripper(fields_or_preset) -> Gripper:
    """The request's gripper: its fields, a preset's name, or (None) the default gripper."""
    if fields_or_preset is None:
        return Gripper()
    if isinstance(fields_or_preset, str):
        return gripper_preset(fields_or_preset)
    return config_io.from_dict(Gripper, fields_or_preset, "gripper")
