"""``binpick setup``: the camera pose and the bin from one frame, written as the files ``plan`` reads."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from .. import config
from .inputs import add_frame_arguments, load_frame_of
from .output import emit

__all__ = ["register"]


def register(subparsers) -> None:
    setup = subparsers.add_parser("setup", help="fit the floor and the bin in one frame: write pose.json and bin.json")
    add_frame_arguments(setup, placed=False)
    setup.add_argument(
        "--out", default="binpick-cell", help="folder for pose.json, bin.json, setup.png (default binpick-cell)"
    )
    setup.add_argument("--json", action="store_true", help="print one JSON object")
    setup.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from ..frame import RGBDFrame
    from ..ortho import OrthoSpec, render_depth
    from ..view.draw import ortho_panel, write_png
    from ..workspace.fit import fit_workspace

    frame, camera_format = load_frame_of(args)
    fit = fit_workspace(frame)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "pose.json").write_text(json.dumps({"T_world_cam": np.round(fit.T_world_cam, 6).tolist()}, indent=2) + "\n")
    config.save(fit.bin, out / "bin.json")
    placed = RGBDFrame(frame.depth, frame.camera.__class__(frame.camera.intrinsics, fit.T_world_cam), frame.color)
    spec = OrthoSpec.for_bin(fit.bin, 320.0, 0.03)
    picture = write_png(
        out / "setup.png", ortho_panel(render_depth(placed.depth, placed.camera, spec, placed.color)), scale=2
    )
    payload = {
        "pose": str(out / "pose.json"),
        "bin": str(out / "bin.json"),
        "picture": str(picture),
        "inner_size": list(fit.bin.inner_size),
        "wall_height": fit.bin.wall_height,
        "walls": fit.walls,
        "camera_height": float(fit.T_world_cam[2, 3]),
        "floor_rms": fit.floor_rms,
        "floor_fraction": fit.floor_fraction,
        "camera_format": camera_format,
    }
    (out / "setup.json").write_text(json.dumps(payload, indent=2) + "\n")
    kind = f"a bin {fit.bin.inner_size[0]:.3f} x {fit.bin.inner_size[1]:.3f} m, walls {fit.bin.wall_height:.3f} m"
    emit(
        args,
        payload,
        f"{kind if fit.walls else 'a table (no walls)'}; camera {payload['camera_height']:.3f} m above "
        f"the floor (floor fit RMS {1000 * fit.floor_rms:.1f} mm); wrote {out}/pose.json, bin.json, setup.png "
        f"(check it by eye), then: binpick plan --pose {out}/pose.json --bin {out}/bin.json ...",
    )
    return 0
