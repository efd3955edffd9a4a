"""``binpick timing``: processing / inference / overall planning time (paper Table II), on the
built-in synthetic frames and, given the frame options of ``binpick plan``, on the user's frame."""

from __future__ import annotations

import argparse
from pathlib import Path

from .inputs import BACKEND_HELP, BACKENDS, add_frame_arguments, load_bin, load_frame_of, load_gripper
from .output import emit, progress

__all__ = ["register"]


def register(subparsers) -> None:
    timing = subparsers.add_parser("timing", help="processing / inference / overall planning time (paper Table II)")
    timing.add_argument("--repeats", type=int, default=20)
    timing.add_argument("--backend", default="auto", choices=BACKENDS, help=BACKEND_HELP)
    timing.add_argument("--model", help="a trained checkpoint folder or shipped model for the default configuration")
    timing.add_argument(
        "--threads", type=int, help="ONNX Runtime's threads (default: every core; 1: one core per cell)"
    )
    timing.add_argument(
        "--synthetic",
        nargs="*",
        default=["small", "large"],
        choices=["small", "large"],
        help="which built-in synthetic frames to time (default both; none: only your frame)",
    )
    own = timing.add_argument_group("your own frame (optional; timed beside the synthetic ones)")
    add_frame_arguments(own)
    own.add_argument("--gripper", help="gripper preset or JSON for your frame (default: the default gripper)")
    timing.add_argument("--json", action="store_true", help="print one JSON object")
    timing.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    from ..eval.timing import run_timing
    from ..pretrained import model_folder

    folder = str(model_folder(args.model)) if args.model else None
    own = None
    if args.depth or args.bag:
        frame, camera_format = load_frame_of(args)
        name = "yours"
        height, width = frame.depth.shape
        own = (
            name,
            f"your frame: {width}x{height} ({camera_format}), {Path(args.depth or args.bag).name}",
            frame,
            load_bin(args.bin),
            load_gripper(args.gripper),
        )
    report = run_timing(
        args.repeats,
        args.backend,
        folder,
        log=progress(args),
        frames=args.synthetic,
        own_frame=own,
        threads=args.threads,
    )
    cpu = report["machine"]
    emit(
        args, report, f"medians over {args.repeats} plans per configuration (ms) on {cpu['cpu']}, {cpu['cores']} cores"
    )
    return 0
