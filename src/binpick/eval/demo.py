"""``binpick demo``: the main job on a fresh machine, headless, with pictures.

With the simulator and a model runtime installed (extras ``sim`` and ``onnx``), the shipped model
picks 20 of 30 objects from a simulated bin (:func:`run_sim_demo`): a progress line per attempt,
the final grasp rate, and pictures of the first plan (colour, reward heatmap, the chosen 6-DoF
grasp).  Without them it shows the imaging pipeline on an exact synthetic bin instead
(:func:`run_imaging_demo`): the orthographic image, the pre-rotated images and grasp windows.
Everything it used is written beside the pictures as resolved JSON.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import config
from ..camera import Camera, D435_640x480, look_at
from ..ortho import OrthoSpec, render_depth
from ..synthetic import SyntheticScene
from ..view.draw import colorize, hstack_panels, ortho_panel, write_png
from ..window import PlanarGrid, crop_window, default_angles, rotate_stack
from ..workspace import Bin

__all__ = ["DemoConfig", "run_demo", "run_imaging_demo", "run_sim_demo", "SimDemoConfig"]


@dataclass(frozen=True)
class DemoConfig:
    """Settings of ``binpick demo``."""

    seed: int = 0
    objects: int = 20
    camera_height: float = 0.45
    """Height of the top-down camera above the bin floor [m]."""
    pixels_per_metre: float = 320.0
    rotations: int = 20
    rotated_image_size: int = 110
    window_size: int = 32


def run_imaging_demo(out: Path, settings: DemoConfig = DemoConfig(), log=print) -> dict:
    """The imaging pipeline on a synthetic bin; writes pictures and JSON into ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(settings.seed)
    bin = Bin()
    scene = SyntheticScene.random(rng, settings.objects, bin)
    camera = Camera(D435_640x480, look_at((0.0, 0.0, settings.camera_height), (0.0, 0.0, 0.0)))
    started = time.perf_counter()
    frame = scene.render(camera)
    log(
        f"[1/4] rendered a synthetic {camera.intrinsics.width}x{camera.intrinsics.height} RGBD frame "
        f"with {settings.objects} objects ({time.perf_counter() - started:.2f} s)"
    )
    spec = OrthoSpec.for_bin(bin, settings.pixels_per_metre)
    ortho, render_ms = _timed_orthographic(frame, camera, spec, bin)
    log(
        f"[2/4] orthographic image {spec.shape[1]}x{spec.shape[0]} px at {spec.pixels_per_metre:g} px/m "
        f"in {render_ms:.2f} ms, {100 * ortho.known_fraction:.1f} % cells known"
    )
    grid = PlanarGrid(
        default_angles(settings.rotations), settings.rotated_image_size, settings.window_size, spec.pixels_per_metre
    )
    started = time.perf_counter()
    stack = rotate_stack(np.nan_to_num(ortho.height, nan=0.0), spec, grid, fill=0.0)
    rotate_ms = 1e3 * (time.perf_counter() - started)
    log(
        f"[3/4] {len(grid.angles)} rotated images of {grid.image_size}x{grid.image_size} px in {rotate_ms:.2f} ms; "
        f"a stride-{grid.stride} network scores {np.prod(grid.shape)} planar grasps per primitive"
    )
    windows = _random_windows(ortho, spec, rng, settings.window_size)
    files = _write_imaging_pictures(out, frame, ortho, stack, windows, bin.wall_height)
    resolved = {"demo": settings, "bin": bin, "camera": camera, "ortho": spec, "grid": grid}
    (out / "config.json").write_text(json.dumps(config.to_dict(resolved), indent=2) + "\n")
    log(f"[4/4] pictures and resolved config written to {out}/")
    return {
        "out": str(out),
        "files": {k: str(v) for k, v in files.items()},
        "ortho_render_ms": render_ms,
        "rotate_ms": rotate_ms,
        "known_fraction": ortho.known_fraction,
        "planar_grasps_per_primitive": int(np.prod(grid.shape)),
    }


def _timed_orthographic(frame, camera, spec: OrthoSpec, bin: Bin):
    """(the frame's orthographic image with the bin's outside painted as wall, the render time [ms]
    after a warm-up that compiles the kernel)."""
    render_depth(frame.depth, camera, spec, frame.color)
    started = time.perf_counter()
    ortho = render_depth(frame.depth, camera, spec, frame.color)
    render_ms = 1e3 * (time.perf_counter() - started)
    return ortho.masked(spec.bin_interior(bin), fill_height=bin.wall_height, fill_color=(70, 90, 160)), render_ms


def _random_windows(ortho, spec: OrthoSpec, rng: np.random.Generator, size: int) -> list[np.ndarray]:
    """Six grasp windows s' (size, size) [m] at random centres and angles, as the network would see them."""
    rows, cols = spec.shape
    centres = spec.pixel_to_plane(rng.integers(10, rows - 10, 6), rng.integers(10, cols - 10, 6))
    picks = [(float(x), float(y)) for x, y in zip(*centres)]
    angles = rng.uniform(-math.pi / 2, math.pi / 2, len(picks))
    return [crop_window(ortho.height, spec, x, y, a, size) for (x, y), a in zip(picks, angles)]


def _write_imaging_pictures(out: Path, frame, ortho, stack, windows, wall_height: float) -> dict:
    """rgb, depth, ortho, rotations and windows PNGs in ``out``; returns their paths by name."""
    height_range = (0.0, wall_height)
    rotations = hstack_panels([colorize(s, height_range) for s in stack[::4]])
    return {
        "rgb": write_png(out / "rgb.png", frame.color),
        "depth": write_png(out / "depth.png", colorize(-frame.depth)),
        "ortho": write_png(out / "ortho.png", ortho_panel(ortho), scale=3),
        "rotations": write_png(out / "rotations.png", rotations, scale=2),
        "windows": write_png(out / "windows.png", hstack_panels([colorize(w, height_range) for w in windows]), scale=6),
    }


@dataclass(frozen=True)
class SimDemoConfig:
    """Settings of the simulated demo (benchmark seed range, never a training seed)."""

    seed: int = 0
    objects: int = 30
    target: int = 20
    model: str = "sim-6dof-v8"


def run_sim_demo(out: Path, settings: SimDemoConfig = SimDemoConfig(), log=print) -> dict:
    """The shipped model picks ``target`` of ``objects`` in the simulator (see the module docstring)."""
    from ..gripper import Gripper
    from ..model.backend import load_model
    from ..planner import Planner, PlannerConfig, PlannerPolicy
    from ..pretrained import model_folder
    from ..sim.scene import SimConfig
    from ..sim.world import SimCell
    from ..view.draw import plan_picture
    from .episode import run_episode

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    gripper = Gripper()
    model = load_model(model_folder(settings.model))
    cell = SimCell(SimConfig(gripper=gripper), "train", count=settings.objects, seed=settings.seed)
    planner = Planner(model, gripper, cell.bin, PlannerConfig(grasps=1))
    policy = PlannerPolicy(planner, np.random.default_rng(settings.seed))
    pictures: dict = {}

    def progress(episode, outcome):
        result = policy.last
        if not pictures:  # the first plan: what the camera saw and what the planner made of it
            pictures["rgb"] = write_png(out / "rgb.png", policy.last_frame.color)
            pictures["plan"] = write_png(out / "plan.png", plan_picture(result))
        grasp = result.grasps[0]
        pose = grasp.pose_plane
        log(
            f"attempt {episode.attempts:2d}: {'picked ' + outcome.object_id if outcome.reward else 'missed':28s} "
            f"b={pose.b:+.2f} c={pose.c:+.2f} rad, primitive {grasp.primitive}, "
            f"plan {result.timing_ms['overall']:.0f} ms | "
            f"{episode.successes}/{settings.target} picked, grasp rate {100 * episode.grasp_rate:.0f}%"
        )

    log(
        f"{settings.target} out of {settings.objects} objects with model '{settings.model}' "
        f"(camera: {cell.camera.backend}, planner backend: {type(model.backend).__name__})"
    )
    result = run_episode(cell, policy, settings.target, settings.objects, settings.seed, on_attempt=progress)
    if not pictures and policy.last is not None:  # nothing was attempted: still show what the planner saw
        pictures["rgb"] = write_png(out / "rgb.png", policy.last_frame.color)
        pictures["plan"] = write_png(out / "plan.png", plan_picture(policy.last))
    summary = {
        "out": str(out),
        **result.to_dict(),
        "files": {k: str(v) for k, v in pictures.items()},
        "seconds": time.perf_counter() - started,
        "model": settings.model,
    }
    summary.pop("rows")
    (out / "config.json").write_text(
        json.dumps({"demo": config.to_dict(settings), "sim": config.to_dict(cell.config)}, indent=2) + "\n"
    )
    (out / "episode.json").write_text(json.dumps(result.to_dict(), indent=2) + "\n")
    log(
        f"grasp rate {100 * result.grasp_rate:.1f}% ({result.successes}/{result.attempts}), stopped: "
        f"{result.stopped_because}; {summary['seconds']:.0f} s; pictures in {out}/"
    )
    return summary


def run_demo(out: Path, log=print, imaging_only: bool = False, seed: int = 0, objects: int | None = None) -> dict:
    """The simulated demo when its packages are installed, else the imaging demo."""
    import importlib.util

    has_sim = importlib.util.find_spec("mujoco") is not None
    has_runtime = importlib.util.find_spec("onnxruntime") is not None or importlib.util.find_spec("torch") is not None
    if imaging_only or not (has_sim and has_runtime):
        if not imaging_only:
            log(
                "the simulator or a model runtime is not installed (pip install -e '.[sim,onnx]'): "
                "showing the imaging pipeline on a synthetic bin instead"
            )
        return run_imaging_demo(out, DemoConfig(seed=seed, objects=objects or 20), log)
    return run_sim_demo(out, SimDemoConfig(seed=seed, objects=objects or 30, target=min(20, objects or 30)), log)
