"""``binpick timing``: processing / inference / overall planning time (paper Table II)."""

from __future__ import annotations

import argparse

from .inputs import BACKENDS
from .output import emit, progress

__all__ = ["register"]


def register(subparsers) -> None:
    timing = subparsers.add_parser("timing", help="processing / inference / overall planning time (paper Table II)")
    timing.add_argument("--repeats", type=int, default=20)
    timing.add_argument("--backend", default="auto", choices=BACKENDS)
    timing.add_argument("--model", help="a trained checkpoint folder or shipped model for the default configuration")
    timing.add_argument("--json", action="store_true", help="print one JSON object")
    timing.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    from ..eval.timing import run_timing
    from ..pretrained import model_folder

    folder = str(model_folder(args.model)) if args.model else None
    report = run_timing(args.repeats, args.backend, folder, log=progress(args))
    emit(args, report, "medians over %d plans per configuration (ms)" % args.repeats)
    return 0
