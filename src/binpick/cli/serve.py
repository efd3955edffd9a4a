"""``binpick serve``: the planner as a warm HTTP service (extra ``serve``)."""

from __future__ import annotations

import argparse
import importlib.util

from ..auth import read_token_file, token_from_env
from ..errors import UsageError
from ..model.backend import BACKENDS
from ..pretrained import DEFAULT_MODEL
from .inputs import BACKEND_HELP
from .output import progress

__all__ = ["register"]


def register(subparsers) -> None:
    serve = subparsers.add_parser("serve", help="plan over HTTP (JSON, OpenAPI at /docs), model and kernels warm")
    serve.add_argument("--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1: this machine)")
    serve.add_argument("--port", type=int, default=8765, help="port (default 8765)")
    serve.add_argument(
        "--model",
        default=DEFAULT_MODEL,
        help=f"checkpoint folder, shipped model (default {DEFAULT_MODEL}) or heuristic",
    )
    serve.add_argument("--backend", default="auto", choices=BACKENDS, help=BACKEND_HELP)
    serve.add_argument("--threads", type=int, help="ONNX Runtime's threads (default: every core; 1: one core per cell)")
    serve.add_argument(
        "--token-file",
        help="require 'Authorization: Bearer TOKEN' on every request but /health, TOKEN from this file's first "
        "line (default: $BINPICK_TOKEN or the file named by $BINPICK_TOKEN_FILE; none: no token, this machine only)",
    )
    serve.add_argument("--token", help="the token itself (visible to every local user in ps: prefer --token-file)")
    serve.add_argument("--max-queue", type=int, default=8, help="requests that may wait for the planner (default 8)")
    serve.add_argument(
        "--max-bin-m2", type=float, default=1.0, help="largest bin floor planned [m^2] (default 1: 1 x 1 m)"
    )
    serve.add_argument("--max-request-mb", type=float, default=32.0, help="largest request body [MB] (default 32)")
    serve.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    if importlib.util.find_spec("fastapi") is None or importlib.util.find_spec("uvicorn") is None:
        raise UsageError("the planning service needs FastAPI and uvicorn: pip install 'binpick[serve]'")
    from ..serve.app import run_server
    from ..serve.service import TOKEN_VARIABLE, ServeConfig

    token = args.token or (read_token_file(args.token_file) if args.token_file else token_from_env(TOKEN_VARIABLE))
    config = ServeConfig(
        args.host,
        args.port,
        args.model,
        args.backend,
        token,
        args.max_queue,
        args.max_request_mb,
        max_bin_m2=args.max_bin_m2,
        threads=args.threads,
    )
    run_server(config, log=progress(args))
    return 0
