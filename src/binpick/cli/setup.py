"""``binpick setup``: the camera pose and the bin from one frame, written as the files ``plan`` reads.

A doubtful fit (:mod:`binpick.workspace.quality`) is refused: exit 2 with one line naming the figure
that failed and the option to pass; ``setup.json`` then holds the figures and every doubt, and no
``pose.json`` or ``bin.json`` is written.
"""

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
    setup.add_argument("--roi", help="look only inside this pixel box X0,Y0,X1,Y1 (the bin and a little around it)")
    setup.add_argument("--mask", help="look only where this PNG (the frame's size) is not black")
    setup.add_argument("--table", action="store_true", help="a table: look for no walls")
    setup.add_argument("--inner-size", help="the bin's known inner size W,H [m] (a catalogue tote)")
    setup.add_argument(
        "--max-tilt", type=float, default=50.0, help="the floor may face the camera this obliquely [deg] (default 50)"
    )
    setup.add_argument(
        "--out", default="binpick-cell", help="folder for pose.json, bin.json, setup.png (default binpick-cell)"
    )
    setup.add_argument("--json", action="store_true", help="print one JSON object")
    setup.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from ..view.draw import write_png
    from ..view.setup import setup_picture
    from ..workspace.fit import fit_workspace
    from ..workspace.quality import SetupLimits, cautions, check_fit, doubts

    frame, camera_format = load_frame_of(args)
    inner_size = _numbers(args.inner_size, 2, "--inner-size", "W,H in metres") if args.inner_size else None
    fit = fit_workspace(frame, region=_region(args, frame.depth.shape), table=args.table, inner_size=inner_size)
    limits = SetupLimits(max_tilt_deg=args.max_tilt)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    picture = write_png(out / "setup.png", setup_picture(frame, fit))
    payload = {
        "picture": str(picture),
        "inner_size": list(fit.bin.inner_size),
        "wall_height": fit.bin.wall_height,
        "walls": fit.walls,
        "camera_height": float(fit.T_world_cam[2, 3]),
        "floor_rms": fit.floor_rms,
        "floor_fraction": fit.floor_fraction,
        "quality": fit.quality.to_dict(),
        "doubts": doubts(fit.quality, fit.walls, limits, size_known=inner_size is not None),
        "warnings": cautions(fit.quality, fit.walls, limits, size_known=inner_size is not None),
        "limits": config.to_dict(limits),
        "camera_format": camera_format,
    }
    (out / "setup.json").write_text(json.dumps(payload, indent=2) + "\n")
    check_fit(
        fit, limits, size_known=inner_size is not None
    )  # a doubtful fit: exit 2 here, with setup.json and the picture to look at
    (out / "pose.json").write_text(json.dumps({"T_world_cam": np.round(fit.T_world_cam, 6).tolist()}, indent=2) + "\n")
    config.save(fit.bin, out / "bin.json")
    payload = {"pose": str(out / "pose.json"), "bin": str(out / "bin.json"), **payload}
    (out / "setup.json").write_text(json.dumps(payload, indent=2) + "\n")
    kind = f"a bin {fit.bin.inner_size[0]:.3f} x {fit.bin.inner_size[1]:.3f} m, walls {fit.bin.wall_height:.3f} m"
    emit(
        args,
        payload,
        f"{kind if fit.walls else 'a table (no walls)'}; camera {payload['camera_height']:.3f} m above "
        f"the floor (floor fit RMS {1000 * fit.floor_rms:.1f} mm); wrote {out}/pose.json, bin.json, setup.png "
        f"(check it by eye), then: binpick plan --pose {out}/pose.json --bin {out}/bin.json ..."
        + "".join(f"\nwarning: {line}" for line in payload["warnings"]),
    )
    return 0


def _numbers(text: str, count: int, option: str, what: str) -> list[float]:
    from ..errors import UsageError

    try:
        values = [float(part) for part in text.split(",")]
    except ValueError:
        values = []
    if len(values) != count:
        raise UsageError(f"{option} takes {what}, got {text!r}")
    return values


def _region(args: argparse.Namespace, shape: tuple[int, int]):
    """(H, W) bool of the pixels ``--roi`` and ``--mask`` leave (None: all)."""
    import numpy as np

    from ..errors import FrameError, UsageError

    region = None
    if args.roi:
        x0, y0, x1, y1 = (int(round(v)) for v in _numbers(args.roi, 4, "--roi", "X0,Y0,X1,Y1 in pixels"))
        if not (0 <= x0 < x1 <= shape[1] and 0 <= y0 < y1 <= shape[0]):
            raise UsageError(f"--roi {args.roi} is not a box inside the {shape[1]}x{shape[0]} frame")
        region = np.zeros(shape, bool)
        region[y0:y1, x0:x1] = True
    if args.mask:
        from ..frame import read_color

        mask = read_color(args.mask).any(axis=2)
        if mask.shape != tuple(shape):
            raise FrameError(
                f"{args.mask}: the mask is {mask.shape[1]}x{mask.shape[0]}, the frame {shape[1]}x{shape[0]}"
            )
        region = mask if region is None else region & mask
    return region
