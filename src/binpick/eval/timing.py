"""``binpick timing``: where a plan's time goes (paper Table II), per bin size.

Each frame is an exact synthetic bin seen by a top-down D435-like camera (640 x 480): ``small``,
the paper-sized 0.28 x 0.18 m bin with 20 objects, and ``large``, a 0.6 x 0.4 m bin with 30
objects.  Each configuration plans ``repeats`` times after a warm-up; processing (orthographic
image, inputs, rotations, candidate mask), inference (the network) and adaption (controller and
checks until one grasp is accepted) are reported as median and interquartile range [ms].

A user's own frame (``binpick timing --depth ... --bin ...``, or ``--bag``) is timed with the
shipped configurations beside them, with the user's gripper and bin.  The report names the machine
(CPU model, cores): absolute times differ 3-4 x between machines of one kind.

Configurations: ``shipped`` (the given or the default shipped model, as ``binpick plan`` runs it:
the candidate cells rated by the split network where that pays, :mod:`binpick.model.sparse`),
``shipped-boxes`` (the whole network on each rotation's candidate box: the planner of 0.2.0 and
0.3.0), ``shipped-full-grid`` (every output cell rated, ``rate_candidates_only=False``: the planner
before 0.2.0), ``shipped-learned`` (for a model that rates lateral variants: the shipped
configuration with ``lateral_policy="learned"``), side by side in the same run, and ``paper`` (the
paper's 8-layer network, 20 rotations of 110 px, randomly initialised: its speed does not depend on
its weights; only where torch is installed, since it is built in torch).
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
from ..workspace import Bin

__all__ = ["run_timing", "FRAMES"]

FRAMES = {
    # name: (bin, objects, camera height [m])
    "small": (Bin(), 20, 0.45),
    "large": (Bin((0.6, 0.4), 0.1), 30, 0.6),
}
"""The synthetic frames timed, by name."""


def _untrained_model(architecture_name: str, rotations: int, gripper: Gripper, folder: Path, backend: str):
    import torch

    from ..model.backend import export_onnx, load_model
    from ..model.checkpoint import ModelCard, save_checkpoint
    from ..model.network import GraspNetwork, architecture

    config = architecture(architecture_name, primitives=gripper.primitive_count)
    # Seeded: the adaption's time depends on which candidates random weights rank first (unseeded,
    # one draw took 25 ms and the next 300 ms, every candidate rejected).
    torch.manual_seed(0)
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


def _installed(package: str) -> bool:
    """Whether ``package`` can be imported (a blocked or broken one counts as missing)."""
    try:
        return importlib.util.find_spec(package) is not None
    except (ImportError, ValueError):
        return False


def _stats(samples: list[float]) -> dict:
    q1, median, q3 = np.percentile(samples, [25, 50, 75])
    return {"median": float(median), "iqr": [float(q1), float(q3)]}


def run_timing(
    repeats: int = 20,
    backend: str = "auto",
    model_folder: str | None = None,
    log=print,
    frames=tuple(FRAMES),
    own_frame: tuple | None = None,
    threads: int | None = None,
) -> dict:
    """Timing of every configuration on every frame, 6-DoF and planar; see the module docstring.

    ``own_frame``: (name, description, :class:`~binpick.frame.RGBDFrame`, bin, gripper) of a user's
    frame, timed with the shipped configurations beside the synthetic ``frames``; ``threads``: ONNX
    Runtime's (None: every core; 1: one core, as for one cell of several on a machine)."""
    from ..info import machine, provenance
    from ..model.backend import load_model
    from ..pretrained import DEFAULT_MODEL, model_path

    shipped = load_model(model_folder or model_path(DEFAULT_MODEL), backend, threads=threads)
    report = {"frames": {}, "repeats": repeats, "model": str(model_folder or DEFAULT_MODEL), "configurations": {}}
    report["threads"] = threads
    report |= {"binpick": provenance(), "machine": machine()}
    with tempfile.TemporaryDirectory() as scratch:
        models = _configurations(shipped, Gripper(), Path(scratch), backend, log)
        for name, description, frame, bin, gripper in _timed_frames(frames, own_frame):
            report["frames"][name] = description
            chosen = models if own_frame is None or name != own_frame[0] else _shipped_only(models)
            for key, row in _time_planners(_planners(name, chosen, gripper, bin), frame, repeats).items():
                report["configurations"][key] = row
                _log_row(log, key, row)
    return report


def _configurations(shipped, gripper: Gripper, scratch: Path, backend: str, log) -> dict:
    """name -> (model, image size or None, rate candidates only, lateral policy) of every configuration."""
    from ..model.backend import RewardModel

    whole = RewardModel(shipped.backend, shipped.card)  # without its split network
    models = {
        "shipped": (shipped, None, True, "model-based"),
        "shipped-boxes": (whole, None, True, "model-based"),
        "shipped-full-grid": (whole, None, False, "model-based"),
    }
    if shipped.card.lateral_variants:  # also as it plans with --lateral learned (6-DoF only)
        models["shipped-learned"] = (shipped, None, True, "learned")
    if _installed("torch"):
        models["paper"] = (
            _untrained_model("paper", 20, gripper, scratch / "paper", backend),
            110,
            False,
            "model-based",
        )
    else:
        log("paper: skipped (the paper's network is built in torch, which is not installed)")
    return models


def _shipped_only(models: dict) -> dict:
    return {name: models[name] for name in ("shipped", "shipped-learned") if name in models}


def _timed_frames(frames, own_frame):
    """(name, description, frame, bin, gripper) of each synthetic frame, then the user's."""
    for frame_name in frames:
        bin, count, height = FRAMES[frame_name]
        scene = SyntheticScene.random(np.random.default_rng(0), count, bin)
        frame = scene.render(Camera(D435_640x480, look_at((0.0, 0.0, height), (0.0, 0.0, 0.0))))
        description = f"synthetic 640x480, {bin.inner_size[0]} x {bin.inner_size[1]} m bin, {count} objects, top-down"
        yield frame_name, description, frame, bin, Gripper()
    if own_frame is not None:
        yield own_frame


def _planners(frame_name: str, models: dict, gripper: Gripper, bin: Bin) -> dict:
    planners = {}
    for name, (model, size, candidates_only, policy) in models.items():
        for mode in ("6dof",) if policy == "learned" else ("6dof", "planar"):
            settings = PlannerConfig(
                mode=mode, image_size=size, grasps=1, rate_candidates_only=candidates_only, lateral_policy=policy
            )
            planners[f"{frame_name}/{name}/{mode}"] = Planner(model, gripper, bin, settings)
    return planners


ROUND = 5
"""Plans per planner and turn (see :func:`_time_planners`)."""


def _time_planners(planners: dict, frame, repeats: int) -> dict:
    """Per planner, medians and IQRs [ms] of ``repeats`` plans, with what was timed.

    The planners take turns, :data:`ROUND` plans each (the first of a turn is a warm-up and not
    counted), so that a slower spell of a shared machine falls on all of them alike and their
    ratios hold, while each plan is timed warm, as a cell that plans frame after frame runs it.
    """
    samples = {key: {"processing": [], "inference": [], "adaption": [], "overall": []} for key in planners}
    while any(len(parts["overall"]) < repeats for parts in samples.values()):
        for key, planner in planners.items():
            planner.plan(frame)  # warm-up: compilation, caches, allocator
            for _ in range(min(ROUND, repeats - len(samples[key]["overall"]))):
                timing = planner.plan(frame).timing_ms
                for part, values in samples[key].items():
                    values.append(timing[part])
    return {key: _described(planner, samples[key]) for key, planner in planners.items()}


def _described(planner: Planner, samples: dict) -> dict:
    """What was timed, and the medians and IQRs of ``samples`` (part -> list of ms)."""
    model = planner.model
    return {
        "architecture": model.card.network.name,
        "rotations": model.card.rotations,
        "image_size": planner.grid.image_size,
        "stride": planner.grid.stride,
        "rate_candidates_only": planner.config.rate_candidates_only,
        "split_network": getattr(model, "split", None) is not None,
        "split_file": getattr(getattr(getattr(model, "split", None), "path", None), "name", None),
        "backend": type(model.backend).__name__,
        "device": str(getattr(model.backend, "device", "cpu")),
        **{k: _stats(v) for k, v in samples.items()},
    }


def _log_row(log, key: str, row: dict) -> None:
    log(
        f"{key:28s} overall {row['overall']['median']:7.1f} ms (processing {row['processing']['median']:.1f}, "
        f"inference {row['inference']['median']:.1f}, adaption {row['adaption']['median']:.1f})"
    )
