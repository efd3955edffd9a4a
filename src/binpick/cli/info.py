"""``binpick info`` (versions, rendering backends, devices) and ``binpick demo`` (the main job)."""

from __future__ import annotations

import argparse
from pathlib import Path

from .. import __version__
from .output import emit, progress

__all__ = ["register"]


def register(subparsers) -> None:
    info = subparsers.add_parser("info", help="versions, rendering backends and devices")
    info.add_argument("--json", action="store_true", help="print one JSON object")
    info.add_argument("--no-torch", action="store_true", help="do not import torch to probe CUDA")
    info.set_defaults(handler=run_info)

    demo = subparsers.add_parser("demo", help="the main job on a fresh machine, headless, with pictures")
    demo.add_argument("--out", default="binpick-demo", help="folder for pictures and JSON (default: binpick-demo)")
    demo.add_argument("--seed", type=int, default=0, help="scene seed (default 0)")
    demo.add_argument("--objects", type=int, help="objects in the bin (default 30; imaging demo 20)")
    demo.add_argument("--imaging", action="store_true", help="the imaging pipeline on a synthetic bin only")
    demo.add_argument("--json", action="store_true", help="print one JSON object")
    demo.set_defaults(handler=run_demo)


def run_info(args: argparse.Namespace) -> int:
    from ..info import collect_info

    info = collect_info(probe_torch=not args.no_torch)
    source = info["binpick"]
    commit = "no commit" if source["commit"] is None else f"commit {source['commit'][:12]}"
    commit += " (dirty)" if source["dirty"] else ""
    lines = [f"binpick {__version__} ({commit}) on Python {info['python']} ({info['platform']})", "packages:"]
    lines += [f"  {name:24s} {version or '-'}" for name, version in info["packages"].items()]
    rendering = info["rendering"]
    lines.append(
        "rendering backends (MuJoCo): "
        + ", ".join(
            f"{name}={'yes' if rendering[name]['available'] else 'no'}" for name in ("egl", "osmesa", "raycast")
        )
    )
    devices = info["devices"]
    lines.append(f"devices: {devices['cpu_count']} CPU cores")
    if devices["torch"]:
        lines.append(f"  torch: {devices['torch']}")
    if devices["onnxruntime"]:
        lines.append(f"  onnxruntime: {devices['onnxruntime']}")
    emit(args, info, "\n".join(lines))
    return 0


def run_demo(args: argparse.Namespace) -> int:
    from ..eval.demo import run_demo as demo

    summary = demo(Path(args.out), log=progress(args), imaging_only=args.imaging, seed=args.seed, objects=args.objects)
    emit(args, summary, f"done: pictures in {args.out}/")
    return 0
