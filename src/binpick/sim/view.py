"""``binpick sim``: build a scene from a seed and write what the camera sees, optionally a grasp video.

The grasp in the video is the simple model-based one that needs no network: the highest known
point of the bin, jaws at a = 0 with the widest primitive, adapted by the lateral controller.
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import cv2
import numpy as np

from .. import config as config_io
from ..cell import GraspCommand
from ..geometry import Pose
from ..lateral import LateralController
from ..ortho import OrthoSpec, render_depth
from ..view.draw import colorize, ortho_panel, write_png
from .scene import SimConfig
from .world import SimCell

__all__ = ["view_scene"]


def _highest_point_grasp(cell: SimCell, controller: LateralController, image, spec: OrthoSpec):
    """The first accepted adaptation among the 50 highest cells inside the bin (None if none)."""
    inside = spec.bin_interior(cell.bin, margin=0.01)
    heights = np.where(inside & image.known, image.height, -np.inf)
    widest = cell.config.gripper.primitive_count - 1
    for flat in np.argsort(heights, axis=None)[::-1][:50]:
        row, col = np.unravel_index(flat, heights.shape)
        x, y = spec.pixel_to_plane(row, col)
        for a in (0.0, math.pi / 2):
            result = controller.adapt(image, float(x), float(y), a, widest, bin=cell.bin)
            if result.accepted:
                pose = Pose(float(x), float(y), result.z, a, result.b, result.c).transformed(spec.T_world_plane)
                return GraspCommand.from_pose(pose, cell.config.gripper.width(widest), widest), result
    return None, None


def _record_grasp(cell: SimCell, controller: LateralController, image, spec, path: Path, log) -> dict | None:
    """Execute the highest-point grasp while recording it to the MP4 ``path``; returns what happened
    (None when no collision-free grasp was found)."""
    command, adaptation = _highest_point_grasp(cell, controller, image, spec)
    if command is None:
        log("no collision-free grasp found for the video")
        return None
    frames = cell.record(every_steps=8)
    outcome = cell.execute(command)
    cell.stop_recording()
    height, width = frames[0].shape[:2]
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), 25, (width, height))
    for rgb in frames:
        writer.write(cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    writer.release()
    log(
        f"grasp: reward {outcome.reward}, b = {adaptation.b:.3f}, c = {adaptation.c:.3f} rad, "
        f"collisions {list(outcome.collisions) or 'none'}; {len(frames)} video frames"
    )
    return {
        "reward": outcome.reward,
        "b": adaptation.b,
        "c": adaptation.c,
        "z": adaptation.z,
        "collisions": list(outcome.collisions),
        "final_width": outcome.final_width,
    }


def view_scene(
    out: Path, sim_config: SimConfig, objects: str, count: int, seed: int, video: bool = False, log=print
) -> dict:
    """Write rgb.png, depth.png, ortho.png, config.json (and grasp.mp4) for one scene into ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    cell = SimCell(sim_config, objects, count, seed)
    log(
        f"scene seed {seed}: {cell.remaining()} objects from '{objects}' settled in {cell.state.settle_steps} steps "
        f"({time.perf_counter() - started:.2f} s, camera: {cell.camera.backend}); {cell.state.lost} fell out"
    )
    frame = cell.observe()
    spec = OrthoSpec.for_bin(cell.bin, 320.0)
    image = render_depth(frame.depth, frame.camera, spec, frame.color)
    image = image.masked(spec.bin_interior(cell.bin), fill_height=cell.bin.wall_height)
    files = {
        "rgb": write_png(out / "rgb.png", frame.color),
        "depth": write_png(out / "depth.png", colorize(-frame.depth)),
        "ortho": write_png(out / "ortho.png", ortho_panel(image), scale=3),
    }
    resolved = {
        "sim": config_io.to_dict(sim_config),
        "objects": str(objects),
        "count": count,
        "seed": seed,
        "ortho": config_io.to_dict(spec),
        "camera": config_io.to_dict(frame.camera),
    }
    summary = {
        "out": str(out),
        "remaining": cell.remaining(),
        "lost": cell.state.lost,
        "settle_steps": cell.state.settle_steps,
        "camera_backend": cell.camera.backend,
        "depth_valid_fraction": frame.valid_fraction,
    }
    if video:
        grasp = _record_grasp(cell, LateralController(sim_config.gripper), image, spec, out / "grasp.mp4", log)
        if grasp is not None:
            files["video"] = out / "grasp.mp4"
            summary["grasp"] = grasp
    (out / "config.json").write_text(json.dumps(resolved, indent=2) + "\n")
    summary["files"] = {k: str(v) for k, v in files.items()}
    cell.camera.close()
    return summary
