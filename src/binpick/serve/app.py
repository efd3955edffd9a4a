"""The HTTP face of the planning service (FastAPI): routes, authentication, limits, error mapping.

Routes: ``GET /health`` (open), ``GET /info``, ``POST /plan``, ``POST /plan/upload`` (the same with
the images as files of a multipart body, no base64), ``POST /outcome``; ``/docs`` and
``/openapi.json`` describe them.  Every error the user can cause is a 4xx with one line in
``detail`` (the CLI's message): 400 bad input (an image claiming more pixels than any sensor is
refused from the body's first bytes, before it is parsed or its token looked at), 401 token, 404
unknown session, 408 a body that stopped arriving, 413 body too large, 422 a malformed request; 503
when the planner is busy with ``max_queue`` waiting requests or a request waited ``max_wait_s`` for
its turn.
Anything else is a 500 and is logged with its traceback; the server keeps serving.
"""

from __future__ import annotations

import asyncio
import json
import socket
import threading
import time
from typing import Annotated

import pydantic_core
from fastapi import Depends, FastAPI, File, Form, Header, Request, UploadFile
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from fastapi.routing import APIRoute
from pydantic import ValidationError
from starlette.concurrency import run_in_threadpool

from .. import __version__
from ..auth import is_loopback, token_matches
from ..errors import BinpickError, UsageError
from .admission import PREFIX_BYTES, oversized_image
from .schema import ErrorResponse, OutcomeRequest, OutcomeResponse, PlanRequest, PlanResponse
from .service import Abandoned, Overloaded, PlanningService, ServeConfig, UnknownSession

__all__ = ["create_app", "run_server"]

_DISCONNECT_POLL_S = 0.1
"""How often a request waiting for its turn looks whether its client is still there [s]."""
_DRAIN_FACTOR = 4
"""An oversized body is read (and dropped) up to this many times the limit before the 413."""
_ERRORS = {status: {"model": ErrorResponse} for status in (400, 401, 404, 408, 413, 422, 503)}


def create_app(service: PlanningService) -> FastAPI:
    """The application around a (warm) service."""
    config = service.config
    app = FastAPI(title="binpick planning service", version=__version__, description=__doc__)
    app.router.route_class = _RustJsonRoute
    app.add_middleware(_BodyLimit, max_bytes=int(config.max_request_mb * 1e6), read_timeout_s=config.read_timeout_s)
    authorized = _token_check(config.token)
    _add_error_handlers(app)

    @app.get("/health")
    def health() -> dict:
        return {"status": "ok", "binpick": __version__}

    @app.get("/info", dependencies=[Depends(authorized)], responses=_ERRORS)
    def info() -> dict:
        return service.info()

    @app.post("/plan", response_model=PlanResponse, dependencies=[Depends(authorized)], responses=_ERRORS)
    async def plan(request: PlanRequest, http: Request) -> dict:
        return await _planned(service, http, request)

    @app.post("/plan/upload", response_model=PlanResponse, dependencies=[Depends(authorized)], responses=_ERRORS)
    async def plan_upload(
        http: Request,
        request: Annotated[str, Form(description="a PlanRequest's JSON whose images' data are empty strings")],
        depth: Annotated[UploadFile, File(description="the depth image's file (its format as in the request)")],
        color: Annotated[
            UploadFile | None, File(description="the colour image's file, if the request names one")
        ] = None,
    ) -> dict:
        """``/plan`` with the images as files of a multipart body: no base64 to encode or decode."""
        files = {"depth": await depth.read(), "color": await color.read() if color is not None else None}
        return await _planned(service, http, _upload_request(request), files)

    @app.post("/outcome", response_model=OutcomeResponse, dependencies=[Depends(authorized)], responses=_ERRORS)
    def outcome(request: OutcomeRequest, http: Request) -> dict:
        return service.outcome(request, _client(http))

    return app


async def _planned(service: PlanningService, http: Request, request: PlanRequest, files: dict | None = None) -> dict:
    """``service.plan`` on a worker thread, told when the client has gone (a waiting request is then not planned)."""
    gone = threading.Event()
    watcher = asyncio.create_task(_watch_disconnect(http, gone))
    try:
        return await run_in_threadpool(service.plan, request, _client(http), gone.is_set, files)
    finally:
        watcher.cancel()


def _upload_request(text: str) -> PlanRequest:
    """The ``request`` part of an upload, validated as ``/plan``'s body is (a 422 naming the field)."""
    try:
        return PlanRequest.model_validate_json(text)
    except ValidationError as error:
        raise RequestValidationError([{**e, "loc": ("body", *e["loc"])} for e in error.errors()]) from None


async def _watch_disconnect(http: Request, gone: threading.Event) -> None:
    while not await http.is_disconnected():
        await asyncio.sleep(_DISCONNECT_POLL_S)
    gone.set()


def _client(http: Request) -> str:
    """Who asks: the peer's address (a session belongs to the client that opened it)."""
    return http.client.host if http.client else ""


def _token_check(token: str | None):
    def authorized(authorization: str | None = Header(None)) -> None:
        if token is None:
            return
        if not token_matches(authorization, token):
            raise _Unauthorized("missing or wrong token: send the header 'Authorization: Bearer TOKEN'")

    return authorized


class _Unauthorized(BinpickError):
    pass


def _add_error_handlers(app: FastAPI) -> None:
    statuses = ((_Unauthorized, 401), (UnknownSession, 404), (Overloaded, 503), (Abandoned, 499), (BinpickError, 400))

    async def user_error(request: Request, error: BinpickError) -> JSONResponse:
        status = next(code for kind, code in statuses if isinstance(error, kind))
        headers = {"Retry-After": "1"} if status == 503 else None
        return JSONResponse({"detail": _one_line(str(error))}, status_code=status, headers=headers)

    async def malformed(request: Request, error: RequestValidationError) -> JSONResponse:
        problems = [f"{'.'.join(str(p) for p in e['loc'][1:]) or 'body'}: {e['msg']}" for e in error.errors()]
        return JSONResponse({"detail": _one_line("malformed request: " + "; ".join(problems))}, status_code=422)

    app.add_exception_handler(BinpickError, user_error)
    app.add_exception_handler(RequestValidationError, malformed)


def _one_line(text: str) -> str:
    return " ".join(part.strip() for part in text.splitlines() if part.strip())


class _RustJsonRequest(Request):
    """A request whose JSON body is parsed by pydantic's Rust parser: a 1 MB body in 0.85 ms on the
    event loop instead of the standard library's 2 ms (work every other request waits behind)."""

    async def json(self):
        if not hasattr(self, "_json"):
            body = await self.body()
            try:
                self._json = pydantic_core.from_json(body)
            except ValueError as error:  # FastAPI answers a JSONDecodeError with its 422
                raise json.JSONDecodeError(str(error), body.decode("utf-8", "replace"), 0) from None
        return self._json


class _RustJsonRoute(APIRoute):
    """The routes of the service, handed :class:`_RustJsonRequest`."""

    def get_route_handler(self):
        handler = super().get_route_handler()

        async def with_rust_json(request: Request):
            return await handler(_RustJsonRequest(request.scope, request.receive))

        return with_rust_json


class _BodyLimit:
    """ASGI middleware: a request body over ``max_bytes`` is answered 413 before it is parsed, and
    one whose first bytes hold an image header claiming more pixels than any sensor 400
    (:mod:`binpick.serve.admission`).

    The body is read here and handed on whole.  A refused one is still read to its end (up to
    ``_DRAIN_FACTOR`` times the limit, then the connection is dropped), so that the client reads
    the answer instead of a reset connection.
    """

    def __init__(self, app, max_bytes: int, read_timeout_s: float = 30.0):
        self.app, self.max_bytes, self.read_timeout_s = app, max_bytes, read_timeout_s

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        try:
            body, refusal = await self._read(receive)
        except TimeoutError:
            return await self._refuse(send, 408, f"the request body stopped arriving for {self.read_timeout_s:g} s")
        if body is None:
            return await self._refuse(send, 413, f"request body over {self.max_bytes / 1e6:g} MB: send a smaller image")
        if refusal is not None:
            return await self._refuse(send, 400, refusal)
        handed = False

        async def replay():
            nonlocal handed
            if handed:
                return await receive()  # after the body: wait for a disconnect
            handed = True
            return {"type": "http.request", "body": body, "more_body": False}

        await self.app(scope, replay, send)

    async def _read(self, receive) -> tuple[bytes | None, str | None]:
        """(the whole body, or None when it is over the limit or the client went away; why its
        first bytes refuse it, or None)."""
        chunks, size, more, refusal, looked = [], 0, True, None, False
        while more and size <= _DRAIN_FACTOR * self.max_bytes:
            message = await asyncio.wait_for(receive(), self.read_timeout_s)
            if message["type"] != "http.request":
                return None, None
            chunk = message.get("body", b"")
            size += len(chunk)
            if size <= self.max_bytes and refusal is None:
                chunks.append(chunk)
            more = message.get("more_body", False)
            if not looked and (size >= PREFIX_BYTES or not more):
                looked, refusal = True, oversized_image(b"".join(chunks))
                chunks = [] if refusal is not None else [b"".join(chunks)]
        return (b"".join(chunks) if size <= self.max_bytes else None), refusal

    async def _refuse(self, send, status: int, detail: str) -> None:
        body = json.dumps({"detail": detail}).encode()
        headers = [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode())]
        headers.append((b"connection", b"close"))
        await send({"type": "http.response.start", "status": status, "headers": headers})
        await send({"type": "http.response.body", "body": body})


def run_server(config: ServeConfig, log=print, http: str = "auto") -> None:
    """Bind the port, load and warm the model, then serve until interrupted; ``http`` is uvicorn's
    HTTP protocol (``auto``: httptools when installed, else h11; ``benchmarks/bench_serve.py --http``
    compares).  The port is bound first, so that a busy one is one line before the model loads and
    "listening" is printed only when it is true."""
    import uvicorn

    listening = _bound_socket(config.host, config.port)
    started = time.perf_counter()
    service = PlanningService(config, log)
    warm_ms = service.warm_up()
    server = uvicorn.Server(uvicorn.Config(create_app(service), http=http, log_level="warning"))
    plain = "" if is_loopback(config.host) else "; plain HTTP beyond this machine: put TLS in front"
    log(
        f"binpick serve: model {config.model} warm in {time.perf_counter() - started:.1f} s (a plan {warm_ms:.0f} ms); "
        f"listening on http://{config.host}:{config.port} (token {'required' if config.token else 'off'}{plain})"
    )
    server.run(sockets=[listening])


def _bound_socket(host: str, port: int) -> socket.socket:
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    listening = socket.socket(family, socket.SOCK_STREAM)
    listening.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        listening.bind((host, port))
    except OSError as error:
        listening.close()
        raise UsageError(
            f"cannot listen on {host}:{port}: {error.strerror} (another server there? pick --port)"
        ) from None
    return listening
