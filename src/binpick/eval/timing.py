"""``binpick timing``: where a plan's time goes (paper Table II), measured on a typical bin frame.

The frame is an exact synthetic bin of 20 objects seen by a top-down D435-like camera.  For each
configuration the planner runs ``repeats`` times after a warm-up; processing (orthographic image,
inputs, rotations), inference (the network) and adaption (controller and checks until the
requested grasps are accepted) are reported as median and interquartile range in milliseconds.
Networks are randomly initialised unless a trained checkpoint is given: their speed does not
depend on their weights (the adaption time does, a little, through how many candidates fail).
"""

from __future__ import annotations

import importlib.util
import tempfile
from pathlib import Path

import numpy as np

from ..camera import Camera, D435_640x480, look_at
from ..gripper import Gripper
from ..planner import Planner, PlannerConfig
from ..synthetic import SyntheticScene

__all__ = ["run_timing", "CONFIGURATIONS"]

CONFIGURATIONS = {
    # name: (architecture, rotations, rotated image size or None for the bin-covering size)
    "default": ("fast", 12, None),
    "paper": ("paper", 20, 110),
}


def _untrained_model(architecture_name: str, rotations: int, gripper: Gripper, folder: Path, backend: str):
    from ..model.backend import export_onnx, load_model
    from ..model.checkpoint import ModelCard, save_checkpoint
    from ..model.network import GraspNetwork, architecture

    config = architecture(architecture_name, primitives=gripper.primitive_count)
    network = GraspNetwork(config).eval()
    card = ModelCard(
        config,
        rotations=rotations,
        primitive_widths=gripper.primitive_widths,
        provenance={"kind": "randomly initialised, for timing only"},
    )
    save_checkpoint(folder, network, card)
    if backend in ("auto", "onnx") and importlib.util.find_spec("onnxruntime"):
        export_onnx(network, card, folder / "model.onnx")
    return load_model(folder, backend)


def _stats(samples: list[float]) -> dict:
    q1, median, q3 = np.percentile(samples, [25, 50, 75])
    return {"median": float(median), "iqr": [float(q1), float(q3)]}


def run_timing(repeats: int = 20, backend: str = "auto", model_folder: str | None = None, log=print) -> dict:
    """Timing of the default and the paper configuration, 6-DoF and planar; see the module docstring."""
    gripper = Gripper()
    scene = SyntheticScene.random(np.random.default_rng(0), 20)
    frame = scene.render(Camera(D435_640x480, look_at((0.0, 0.0, 0.45), (0.0, 0.0, 0.0))))
    report = {"frame": "synthetic 640x480, 20 objects, top-down", "repeats": repeats, "configurations": {}}
    with tempfile.TemporaryDirectory() as scratch:
        for name, (arch, rotations, size) in CONFIGURATIONS.items():
            if model_folder and name == "default":
                from ..model.backend import load_model

                model = load_model(model_folder, backend)
            else:
                model = _untrained_model(arch, rotations, gripper, Path(scratch) / name, backend)
            for mode in ("6dof", "planar"):
                planner = Planner(model, gripper, scene.bin, PlannerConfig(mode=mode, image_size=size, grasps=1))
                planner.plan(frame)  # warm-up: compilation, caches, allocator
                samples = {"processing": [], "inference": [], "adaption": [], "overall": []}
                for _ in range(repeats):
                    timing = planner.plan(frame).timing_ms
                    for key in samples:
                        samples[key].append(timing[key])
                key = f"{name}/{mode}"
                report["configurations"][key] = {
                    "architecture": arch,
                    "rotations": rotations,
                    "image_size": planner.grid.image_size,
                    "stride": planner.grid.stride,
                    "backend": type(model.backend).__name__,
                    "device": str(getattr(model.backend, "device", "cpu")),
                    **{k: _stats(v) for k, v in samples.items()},
                }
                log(
                    f"{key:16s} overall {report['configurations'][key]['overall']['median']:7.1f} ms "
                    f"(processing {report['configurations'][key]['processing']['median']:.1f}, "
                    f"inference {report['configurations'][key]['inference']['median']:.1f}, "
                    f"adaption {report['configurations'][key]['adaption']['median']:.1f})"
                )
    return report
