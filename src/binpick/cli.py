"""The ``binpick`` command line.

Every subcommand prints a human-readable summary, or with ``--json`` one JSON object on stdout
(progress goes to stderr then), so scripts can rely on it.  Exit codes: 0 success, 2 bad input
(a clear message on stderr, no traceback), 1 an unexpected failure.

Subcommands: ``info``, ``demo``, ``ortho``, ``plan``, ``timing``, ``sim``, ``learn``, ``train``,
``validate``, ``bench``, ``report``.  See ``binpick SUBCOMMAND --help``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

from . import __version__, config
from .config import ConfigError

__all__ = ["main", "build_parser"]


class UsageError(Exception):
    """Bad input from the user: reported in one line, exit code 2."""


def _emit(args: argparse.Namespace, payload: dict, text: str) -> None:
    if getattr(args, "json", False):
        json.dump(payload, sys.stdout, indent=2, default=str)
        sys.stdout.write("\n")
    else:
        print(text)


def _log(args: argparse.Namespace):
    stream = sys.stderr if getattr(args, "json", False) else sys.stdout
    return lambda message: print(message, file=stream, flush=True)


def _cmd_info(args: argparse.Namespace) -> int:
    from .info import collect_info

    info = collect_info(probe_torch=not args.no_torch)
    lines = [f"binpick {__version__} on Python {info['python']} ({info['platform']})", "packages:"]
    lines += [f"  {name:24s} {version or '-'}" for name, version in info["packages"].items()]
    rendering = info["rendering"]
    lines.append("rendering backends (MuJoCo): " + ", ".join(
        f"{name}={'yes' if rendering[name]['available'] else 'no'}" for name in ("egl", "osmesa", "raycast")))
    devices = info["devices"]
    lines.append(f"devices: {devices['cpu_count']} CPU cores")
    if devices["torch"]:
        lines.append(f"  torch: {devices['torch']}")
    if devices["onnxruntime"]:
        lines.append(f"  onnxruntime: {devices['onnxruntime']}")
    _emit(args, info, "\n".join(lines))
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    from .eval.demo import run_demo

    summary = run_demo(Path(args.out), log=_log(args), imaging_only=args.imaging, seed=args.seed, objects=args.objects)
    _emit(args, summary, f"done: pictures in {args.out}/")
    return 0


def _frame_and_bin(args: argparse.Namespace):
    """The RGBD frame and the bin named on the command line (the bin defaults to Bin())."""
    from .frame import load_frame
    from .workspace import Bin

    frame = load_frame(args.depth, args.intrinsics, args.depth_unit, args.color, args.pose)
    return frame, (config.load(Bin, args.bin) if args.bin else Bin())


def _add_frame_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--depth", required=True, help="depth image (.png uint16, .npy, .npz)")
    parser.add_argument("--depth-unit", required=True,
                        help="unit of the depth values: m, mm, 0.1mm, um, or metres per count (e.g. 0.00025)")
    parser.add_argument("--intrinsics", required=True, help="intrinsics JSON (or a 3x3 matrix text file)")
    parser.add_argument("--color", help="colour image (PNG/JPEG) registered to the depth")
    parser.add_argument("--pose", help="camera pose T_world_cam (JSON or 4x4 text); default: world = camera")
    parser.add_argument("--bin", help="bin JSON (inner_size, wall_height, wall_thickness, T_world_bin)")


def _load_model(name: str, backend: str, gripper):
    """A reward model from a checkpoint folder, a shipped model's name, or ``heuristic``."""
    if name == "heuristic":
        from .model.heuristic import HeightHeuristic

        return HeightHeuristic(gripper.primitive_widths, finger_thickness=gripper.finger_thickness,
                               finger_width=gripper.finger_width)
    import importlib.util

    from .model.backend import load_model
    from .pretrained import model_folder

    folder = model_folder(name)
    if importlib.util.find_spec("onnxruntime") is None and importlib.util.find_spec("torch") is None:
        raise UsageError("running a trained model needs ONNX Runtime or torch: pip install 'binpick[onnx]'")
    return load_model(folder, backend)


def _cmd_plan(args: argparse.Namespace) -> int:
    from .draw import plan_picture, write_png
    from .gripper import Gripper
    from .planner import Planner, PlannerConfig

    frame, bin = _frame_and_bin(args)
    gripper = config.load(Gripper, args.gripper) if args.gripper else Gripper()
    model = _load_model(args.model, args.backend, gripper)
    planner = Planner(model, gripper, bin, PlannerConfig(mode=args.mode, selection=args.selection, grasps=args.grasps))
    result = planner.plan(frame)
    payload = {**result.to_dict(), "model": args.model, "mode": args.mode, "gripper": config.to_dict(gripper),
               "bin": config.to_dict(bin), "planner": config.to_dict(planner.config)}
    if args.draw:
        payload["drawing"] = str(write_png(args.draw, plan_picture(result)))
    if result.grasps:
        best = result.grasps[0]
        p = best.pose_world
        text = (f"{len(result.grasps)} grasp(s); best: reward {best.reward:.3f}, primitive {best.primitive} "
                f"({best.width * 100:.1f} cm), world x={p.x:.4f} y={p.y:.4f} z={p.z:.4f} m, "
                f"a={p.a:.3f} b={p.b:.3f} c={p.c:.3f} rad; {result.timing_ms['overall']:.1f} ms")
    elif result.rejections == {"bin_looks_empty": 1}:
        text = (f"no grasp: the bin looks empty (its floor is seen and nothing on it stands "
                f"{planner.config.min_centre_height * 1000:.0f} mm high)")
    else:
        text = f"no grasp found; rejections: {result.rejections}"
    _emit(args, payload, text)
    return 0


def _cmd_timing(args: argparse.Namespace) -> int:
    from .eval.timing import run_timing

    from .pretrained import model_folder

    folder = str(model_folder(args.model)) if args.model else None
    report = run_timing(args.repeats, args.backend, folder, log=_log(args))
    _emit(args, report, "medians over %d plans per configuration (ms)" % args.repeats)
    return 0


def _cmd_learn(args: argparse.Namespace) -> int:
    from .learn.loop import LearnConfig, learn

    saved = Path(args.out) / "config.json"
    if args.config:
        learn_config = config.load(LearnConfig, args.config)
    elif saved.is_file():  # resuming: the run's own settings, unless --config names others
        learn_config = config.load(LearnConfig, saved)
    else:
        learn_config = LearnConfig()
    if args.attempts is not None:
        learn_config = dataclasses.replace(learn_config, attempts=args.attempts)
    if args.mode is not None:
        learn_config = dataclasses.replace(learn_config, mode=args.mode)
    if args.workers is not None:
        learn_config = dataclasses.replace(learn_config, workers=args.workers)
    summary = learn(Path(args.out), learn_config, log=_log(args))
    _emit(args, summary, f"done: {summary['attempts']} attempts, {summary['successes']} successes; newest model "
          f"{summary['newest_checkpoint']}")
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    from .eval.bench import SCENARIOS, BenchConfig, run_bench
    from .gripper import Gripper
    from .workspace import Bin

    names = list(SCENARIOS) if args.scenario == ["all"] else args.scenario
    unknown = [name for name in names if name not in SCENARIOS]
    if unknown:
        raise UsageError(f"unknown scenario(s) {unknown}; scenarios: {', '.join(SCENARIOS)} (or 'all')")
    gripper = config.load(Gripper, args.gripper) if args.gripper else None
    bin = config.load(Bin, args.bin) if args.bin else None
    stream = sys.stderr if args.json == "-" else sys.stdout
    log = lambda message: print(message, file=stream, flush=True)  # noqa: E731
    results = []
    for name in names:
        for policy in args.policy:
            settings = BenchConfig(name, policy, args.model, args.seed, args.attempts, args.objects, args.backend,
                                   args.rotations)
            result = run_bench(settings, log, gripper, bin)
            results.append(result)
            log(f"{name} [{policy}]: grasp rate {100 * result['grasp_rate']:.1f} +- {100 * result['standard_error']:.1f} % "
                f"({result['successes']}/{result['attempts']}, {result['episodes_run']} episodes, "
                f"declutter {100 * result['declutter_rate']:.1f} %; {result['seconds']:.0f} s)")
            if args.out:
                folder = Path(args.out)
                folder.mkdir(parents=True, exist_ok=True)
                (folder / f"{name}.{policy}.json").write_text(json.dumps(result, indent=2, default=str) + "\n")
    if args.json:
        payload = results[0] if len(results) == 1 else {"results": results}
        text = json.dumps(payload, indent=2, default=str) + "\n"
        if args.json == "-":
            sys.stdout.write(text)
        else:
            Path(args.json).write_text(text)
    return 0


def _cmd_report(args: argparse.Namespace) -> int:
    from .eval.report import write_lateral_csv, write_report

    folder = Path(args.results)
    folder.mkdir(parents=True, exist_ok=True)
    if args.store:
        _log(args)(f"Fig. 6 data from {args.store} -> {write_lateral_csv(args.store, folder / 'lateral.csv')}")
    path = write_report(folder, log=_log(args))
    _emit(args, {"report": str(path)}, f"report: {path}")
    return 0


def _cmd_train(args: argparse.Namespace) -> int:
    from .data.store import AttemptStore
    from .learn.train import TrainConfig, train_network
    from .learn.windows import windows_from_attempts
    from .model.checkpoint import ModelCard, save_checkpoint
    from .model.inputs import InputConfig
    from .model.network import architecture

    network_config = architecture(args.architecture, aux_lateral=args.aux_lateral, aux_width=args.aux_width,
                                  input_channels=args.channels)
    inputs = InputConfig(channels=args.channels)
    with AttemptStore(args.store, readonly=True) as store:
        attempts = store.attempts()
        if args.limit:
            attempts = attempts[: args.limit]
    windows = windows_from_attempts(attempts, network_config.receptive_field, inputs)
    train_config = TrainConfig(learning_rate=args.learning_rate, steps=args.steps, seed=args.seed)
    network, report = train_network(windows, network_config, train_config, log=_log(args))
    card = ModelCard(network_config, inputs, rotations=args.rotations,
                     provenance={"command": "binpick train", "store": str(args.store), "attempts": len(attempts),
                                 "train": report})
    save_checkpoint(args.out, network, card)
    _emit(args, {"checkpoint": str(args.out), **report},
          f"checkpoint {args.out}: validation BCE {report['validation_bce']:.4f}")
    return 0


def _cmd_validate(args: argparse.Namespace) -> int:
    from .data.store import AttemptStore

    with AttemptStore(args.store, readonly=True) as store:
        report = store.validate()
        if args.export:
            report["export"] = str(store.export(args.export))
    _emit(args, report, f"{args.store}: ok, {report['attempts']} attempts ({report['successes']} successes) "
          f"in {report['scenes']} scenes, schema version {report['schema_version']}")
    return 0


def _cmd_ortho(args: argparse.Namespace) -> int:
    import numpy as np

    from .draw import ortho_panel, write_png
    from .ortho import OrthoSpec, render_depth

    frame, bin = _frame_and_bin(args)
    spec = OrthoSpec.for_bin(bin, args.pixels_per_metre, args.margin)
    started = time.perf_counter()
    image = render_depth(frame.depth, frame.camera, spec, frame.color)
    elapsed_ms = 1e3 * (time.perf_counter() - started)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    picture = write_png(out / "ortho.png", ortho_panel(image), scale=args.scale)
    np.save(out / "ortho_height.npy", image.height)
    resolved = {"bin": config.to_dict(bin), "ortho": config.to_dict(spec), "camera": config.to_dict(frame.camera),
                "depth_unit": args.depth_unit}
    (out / "config.json").write_text(json.dumps(resolved, indent=2) + "\n")
    payload = {
        "picture": str(picture),
        "height": str(out / "ortho_height.npy"),
        "config": str(out / "config.json"),
        "shape": list(spec.shape),
        "known_fraction": image.known_fraction,
        "depth_valid_fraction": frame.valid_fraction,
        "render_ms": elapsed_ms,
    }
    _emit(args, payload, f"orthographic image {spec.shape[1]}x{spec.shape[0]} px, "
          f"{100 * image.known_fraction:.1f} % known (depth {100 * frame.valid_fraction:.1f} % valid): {picture}")
    return 0


def _cmd_sim(args: argparse.Namespace) -> int:
    import importlib.util

    if importlib.util.find_spec("mujoco") is None:
        raise UsageError("the simulator needs MuJoCo: pip install 'binpick[sim]'")
    from .gripper import Gripper
    from .sim.scene import DepthNoise, SimConfig
    from .sim.view import view_scene
    from .workspace import Bin

    gripper = config.load(Gripper, args.gripper) if args.gripper else Gripper()
    if args.short_fingers:
        gripper = gripper.with_short_fingers()
    bin = config.load(Bin, args.bin) if args.bin else Bin()
    sim_config = SimConfig(bin=bin, gripper=gripper, camera_tilt=args.camera_tilt,
                           noise=DepthNoise(enabled=not args.no_noise), camera_backend=args.camera_backend)
    summary = view_scene(Path(args.out), sim_config, args.object_set, args.objects, args.seed, args.video, log=_log(args))
    _emit(args, summary, f"done: pictures in {args.out}/")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="binpick", description="Learned 6-DoF bin picking with model-based adaptive primitives.")
    parser.add_argument("--version", action="version", version=f"binpick {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    info = sub.add_parser("info", help="versions, rendering backends and devices")
    info.add_argument("--json", action="store_true", help="print one JSON object")
    info.add_argument("--no-torch", action="store_true", help="do not import torch to probe CUDA")
    info.set_defaults(handler=_cmd_info)

    demo = sub.add_parser("demo", help="the main job on a fresh machine, headless, with pictures")
    demo.add_argument("--out", default="binpick-demo", help="folder for pictures and JSON (default: binpick-demo)")
    demo.add_argument("--seed", type=int, default=0, help="scene seed (default 0)")
    demo.add_argument("--objects", type=int, help="objects in the bin (default 30; imaging demo 20)")
    demo.add_argument("--imaging", action="store_true", help="the imaging pipeline on a synthetic bin only")
    demo.add_argument("--json", action="store_true", help="print one JSON object")
    demo.set_defaults(handler=_cmd_demo)

    ortho = sub.add_parser("ortho", help="render an RGBD frame on disk into an orthographic image of the bin")
    _add_frame_arguments(ortho)
    ortho.add_argument("--pixels-per-metre", type=float, default=320.0, help="resolution [px/m] (default 320)")
    ortho.add_argument("--margin", type=float, default=0.02, help="border around the bin [m] (default 0.02)")
    ortho.add_argument("--scale", type=int, default=3, help="enlarge the picture this many times (default 3)")
    ortho.add_argument("--out", default="binpick-ortho", help="output folder (default: binpick-ortho)")
    ortho.add_argument("--json", action="store_true", help="print one JSON object")
    ortho.set_defaults(handler=_cmd_ortho)

    plan = sub.add_parser("plan", help="plan 6-DoF grasps for an RGBD frame on disk")
    _add_frame_arguments(plan)
    plan.add_argument("--gripper", help="gripper JSON (see binpick.gripper.Gripper)")
    plan.add_argument("--model", default="sim-6dof-v8",
                      help="checkpoint folder, a shipped model (default: sim-6dof-v8), or 'heuristic' (model-free baseline)")
    plan.add_argument("--backend", default="auto", choices=["auto", "torch", "onnx"])
    plan.add_argument("--mode", default="6dof", choices=["6dof", "planar"])
    plan.add_argument("--selection", default="greedy", choices=["greedy", "top_k", "boltzmann", "epsilon_greedy", "uniform"])
    plan.add_argument("--grasps", type=int, default=5, help="how many ranked grasps to return (default 5)")
    plan.add_argument("--draw", help="write a picture (image, reward heatmap, grasps) to this PNG")
    plan.add_argument("--json", action="store_true", help="print one JSON object")
    plan.set_defaults(handler=_cmd_plan)

    timing = sub.add_parser("timing", help="processing / inference / overall planning time (paper Table II)")
    timing.add_argument("--repeats", type=int, default=20)
    timing.add_argument("--backend", default="auto", choices=["auto", "torch", "onnx"])
    timing.add_argument("--model", help="a trained checkpoint folder or shipped model for the default configuration")
    timing.add_argument("--json", action="store_true", help="print one JSON object")
    timing.set_defaults(handler=_cmd_timing)

    learn = sub.add_parser("learn", help="start or resume a self-supervised learning run in the simulator")
    learn.add_argument("--out", required=True, help="run folder (the same command resumes an interrupted run)")
    learn.add_argument("--config", help="LearnConfig JSON (schedule, network, training, objects; default: the "
                       "run's own config.json when --out holds one, else the defaults)")
    learn.add_argument("--attempts", type=int, help="stop after this many attempts (overrides the config)")
    learn.add_argument("--mode", choices=["6dof", "planar"], help="controller mode while collecting")
    learn.add_argument("--workers", type=int, help="collector processes (0: collect and train alternately in one "
                       "process, reproducible; N: N collectors, training beside them); may change on resume")
    learn.add_argument("--json", action="store_true", help="print one JSON object at the end")
    learn.set_defaults(handler=_cmd_learn)

    train = sub.add_parser("train", help="train a network from an attempt store")
    train.add_argument("--store", required=True, help="attempts.sqlite")
    train.add_argument("--out", required=True, help="checkpoint folder to write")
    train.add_argument("--architecture", default="fast", choices=["fast", "paper"])
    train.add_argument("--channels", type=int, default=4, choices=[1, 4], help="4 = RGBD, 1 = depth only")
    train.add_argument("--rotations", type=int, default=12)
    train.add_argument("--aux-lateral", action="store_true", help="auxiliary head: the controller's b, c")
    train.add_argument("--aux-width", action="store_true", help="auxiliary head: the final gripper width")
    train.add_argument("--steps", type=int, default=2000)
    train.add_argument("--learning-rate", type=float, default=1e-4)
    train.add_argument("--limit", type=int, help="use only the first N attempts")
    train.add_argument("--seed", type=int, default=0)
    train.add_argument("--json", action="store_true")
    train.set_defaults(handler=_cmd_train)

    bench = sub.add_parser("bench", help="grasp rate of a named scenario in the simulator (paper Table I)")
    bench.add_argument("scenario", nargs="+", help="scenario name(s), or 'all' (see binpick.bench)")
    bench.add_argument("--policy", nargs="+", default=["model"], choices=["model", "random", "heuristic"],
                       help="model (default), and/or the baselines random and heuristic")
    bench.add_argument("--model", help="checkpoint folder or shipped model (default: the scenario's shipped model)")
    bench.add_argument("--seed", type=int, default=0, help="first episode's scene seed (default 0)")
    bench.add_argument("--attempts", type=int, default=100, help="at least this many attempts (default 100)")
    bench.add_argument("--objects", help="object set or a folder of meshes (default: the scenario's)")
    bench.add_argument("--gripper", help="gripper JSON replacing the scenario's")
    bench.add_argument("--bin", help="bin JSON replacing the default bin")
    bench.add_argument("--backend", default="auto", choices=["auto", "torch", "onnx"])
    bench.add_argument("--rotations", type=int, help="rotations shown to the network (default: the model's)")
    bench.add_argument("--out", help="also write one JSON per scenario and policy into this folder")
    bench.add_argument("--json", nargs="?", const="-", help="write the JSON result to this file, or '-' for stdout")
    bench.set_defaults(handler=_cmd_bench)

    report = sub.add_parser("report", help="Markdown report with the paper's tables and figures from measured results")
    report.add_argument("--results", default="results", help="results folder to read and write (default: results)")
    report.add_argument("--store", help="a 6-DoF run's attempts.sqlite: (re)compute the Fig. 6 data from it")
    report.add_argument("--json", action="store_true")
    report.set_defaults(handler=_cmd_report)

    validate = sub.add_parser("validate", help="check an attempt store (integrity, schema, images)")
    validate.add_argument("store")
    validate.add_argument("--export", help="also write all attempts as NumPy arrays to this .npz")
    validate.add_argument("--json", action="store_true")
    validate.set_defaults(handler=_cmd_validate)

    sim = sub.add_parser("sim", help="build a simulated scene from a seed; write its images (and a grasp video)")
    sim.add_argument("--seed", type=int, default=0, help="scene seed (default 0)")
    sim.add_argument("--objects", type=int, default=20, help="objects in the pick bin (default 20)")
    sim.add_argument("--object-set", default="train", help="train, test, flat, pybullet-train/-test, or a mesh folder")
    sim.add_argument("--gripper", help="gripper JSON (see binpick.gripper.Gripper)")
    sim.add_argument("--short-fingers", action="store_true", help="fingers shorter than the walls are high")
    sim.add_argument("--bin", help="bin JSON (inner_size, wall_height, wall_thickness)")
    sim.add_argument("--camera-tilt", type=float, default=0.0, help="camera tilt about world x [rad] (default 0)")
    sim.add_argument("--camera-backend", default="auto", choices=["auto", "egl", "osmesa", "raycast"])
    sim.add_argument("--no-noise", action="store_true", help="exact depth, no sensor noise model")
    sim.add_argument("--video", action="store_true", help="also execute one grasp and write grasp.mp4")
    sim.add_argument("--out", default="binpick-sim", help="output folder (default: binpick-sim)")
    sim.add_argument("--json", action="store_true", help="print one JSON object")
    sim.set_defaults(handler=_cmd_sim)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "handler", None):
        parser.print_help()
        return 0
    try:
        return args.handler(args)
    except KeyboardInterrupt:
        print(f"binpick {args.command}: interrupted; what was committed is kept", file=sys.stderr)
        return 130
    except (UsageError, ConfigError, ValueError, FileNotFoundError) as error:
        print(f"binpick {args.command}: error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
