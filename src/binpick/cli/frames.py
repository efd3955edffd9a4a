"""``binpick ortho`` and ``binpick plan``: an RGBD frame on disk -> orthographic image / ranked grasps."""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import time
from pathlib import Path

from .. import config
from ..lateral.config import LATERAL_POLICIES, ControllerMode
from ..model.selection import METHODS
from ..pretrained import DEFAULT_MODEL
from .inputs import BACKEND_HELP, BACKENDS, add_frame_arguments, load_frame_and_bin, load_gripper, load_reward_model
from .output import emit

__all__ = ["register"]


def register(subparsers) -> None:
    ortho = subparsers.add_parser("ortho", help="render an RGBD frame on disk into an orthographic image of the bin")
    add_frame_arguments(ortho)
    ortho.add_argument("--pixels-per-metre", type=float, default=320.0, help="resolution [px/m] (default 320)")
    ortho.add_argument("--margin", type=float, default=0.02, help="border around the bin [m] (default 0.02)")
    ortho.add_argument("--scale", type=int, default=3, help="enlarge the picture this many times (default 3)")
    ortho.add_argument("--out", default="binpick-ortho", help="output folder (default: binpick-ortho)")
    ortho.add_argument("--json", action="store_true", help="print one JSON object")
    ortho.set_defaults(handler=run_ortho)

    plan = subparsers.add_parser("plan", help="plan 6-DoF grasps for an RGBD frame on disk")
    add_frame_arguments(plan)
    plan.add_argument(
        "--gripper", help="gripper JSON (docs/gripper.md) or a preset: franka-hand, robotiq-2f-85, robotiq-2f-140, ..."
    )
    plan.add_argument(
        "--model",
        default=DEFAULT_MODEL,
        help=f"checkpoint folder, a shipped model (default: {DEFAULT_MODEL}), or 'heuristic' (model-free baseline)",
    )
    plan.add_argument("--backend", default="auto", choices=BACKENDS, help=BACKEND_HELP)
    plan.add_argument("--threads", type=int, help="ONNX Runtime's threads (default: every core; 1: one core per cell)")
    plan.add_argument("--mode", default=ControllerMode.SIX_DOF.value, choices=[m.value for m in ControllerMode])
    plan.add_argument("--selection", default="greedy", choices=METHODS)
    plan.add_argument("--grasps", type=int, default=5, help="how many ranked grasps to return (default 5)")
    plan.add_argument(
        "--lateral",
        default="model-based",
        choices=LATERAL_POLICIES,
        help="how b and c are chosen: the model-based controller (default) or a learned-lateral model's variants",
    )
    plan.add_argument(
        "--view",
        nargs="?",
        const="viewer",
        metavar="FILE.rrd",
        help="3D view in rerun (extra 'view'): the point cloud, the bin, the gripper at every grasp, the heatmap; "
        "with a file name, save the recording there instead of opening the viewer",
    )
    plan.add_argument(
        "--fallback",
        action="store_true",
        help='when nothing passes every check, return too-shallow grasps (marked "relaxed": "too_shallow")',
    )
    _add_robot_arguments(plan)
    plan.add_argument(
        "--ros-bag", help="also write the grasps as a ROS 2 bag (MCAP) folder: PoseArray and arrow markers"
    )
    plan.add_argument("--draw", help="write a picture (image, reward heatmap, grasps) to this PNG")
    plan.add_argument("--server", help="ask binpick serve at this URL (e.g. http://127.0.0.1:8765) instead")
    plan.add_argument("--token", help="the server's token (with --server)")
    plan.add_argument("--session", help="a session id for the server: failures reported in it are avoided")
    plan.add_argument("--json", action="store_true", help="print one JSON object")
    plan.set_defaults(handler=run_plan)


def run_ortho(args: argparse.Namespace) -> int:
    import numpy as np

    from ..ortho import OrthoSpec, render_depth
    from ..view.draw import ortho_panel, write_png
    from ..workspace.diagnose import view_hint

    frame, bin, camera_format = load_frame_and_bin(args)
    spec = OrthoSpec.for_bin(bin, args.pixels_per_metre, args.margin).reaching_up_to(frame.camera.T_world_cam)
    started = time.perf_counter()
    image = render_depth(frame.depth, frame.camera, spec, frame.color)
    elapsed_ms = 1e3 * (time.perf_counter() - started)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    picture = write_png(out / "ortho.png", ortho_panel(image), scale=args.scale)
    np.save(out / "ortho_height.npy", image.height)
    resolved = {
        "bin": config.to_dict(bin),
        "ortho": config.to_dict(spec),
        "camera": config.to_dict(frame.camera),
        "depth_unit": args.depth_unit,
        "camera_format": camera_format,
    }
    (out / "config.json").write_text(json.dumps(resolved, indent=2) + "\n")
    payload = {
        "picture": str(picture),
        "height": str(out / "ortho_height.npy"),
        "config": str(out / "config.json"),
        "shape": list(spec.shape),
        "known_fraction": image.known_fraction,
        "depth_valid_fraction": frame.valid_fraction,
        "render_ms": elapsed_ms,
        "camera_format": camera_format,
        "hint": view_hint(frame, bin),
    }
    emit(
        args,
        payload,
        f"orthographic image {spec.shape[1]}x{spec.shape[0]} px, "
        f"{100 * image.known_fraction:.1f} % known (depth {100 * frame.valid_fraction:.1f} % valid; camera: "
        f"{camera_format}): {picture}" + (f"\nhint: {payload['hint']}" if payload["hint"] else ""),
    )
    return 0


def run_plan(args: argparse.Namespace) -> int:
    if args.server:
        payload = _plan_on_server(args)
    else:
        payload = _plan_here(args)
    emit(args, payload, _plan_summary(payload))
    return 0


def _add_robot_arguments(plan) -> None:
    plan.add_argument(
        "--base-pose",
        help="T_base_world (JSON key T_base_world, or 4x4 text): each grasp also in the robot's base frame, "
        "with waypoints and the gripper command (docs/conventions.md)",
    )
    plan.add_argument(
        "--robot",
        help="with --base-pose: reject grasps this arm cannot reach or where a link would touch the bin "
        "(fr3; extra 'franka')",
    )


def _plan_here(args: argparse.Namespace) -> dict:
    from .. import jit
    from ..frame import read_transform
    from ..planner import Planner, PlannerConfig, plan_report
    from ..view.draw import plan_picture, write_png

    frame, bin, camera_format = load_frame_and_bin(args)
    gripper = load_gripper(args.gripper)
    model = load_reward_model(args.model, args.backend, gripper, args.threads)
    planner = Planner(
        model,
        gripper,
        bin,
        PlannerConfig(
            mode=args.mode,
            selection=args.selection,
            grasps=args.grasps,
            fallback=args.fallback,
            lateral_policy=args.lateral,
        ),
    )
    with jit.interpreted() if os.environ.get("BINPICK_JIT", "auto") != "compile" else contextlib.nullcontext():
        result = planner.plan(frame)  # one plan: its kernels interpreted unless numba runs already
    base = (
        read_transform(args.base_pose, "T_base_world", "robot base pose", "world-to-base") if args.base_pose else None
    )
    payload = {**plan_report(result, planner, args.model, base), "camera_format": camera_format}
    if args.robot:
        payload = _reachable(payload, args.robot, bin, base, frame.camera.T_world_cam)
    if "no_candidate_over_the_bin" in result.rejections:
        from ..workspace.diagnose import view_hint

        payload["hint"] = view_hint(frame, bin)
    if args.draw:
        payload["drawing"] = str(write_png(args.draw, plan_picture(result)))
    if args.ros_bag:
        from ..view.ros_bag import write_plan_bag

        payload["ros_bag"] = str(write_plan_bag(args.ros_bag, payload))
    if args.view:
        from ..view.scene3d import record_plan

        saved = record_plan(result, frame, planner, None if args.view == "viewer" else args.view)
        payload["view"] = str(saved) if saved else "viewer"
    return payload


def _reachable(payload: dict, robot: str, bin, T_base_world, T_world_cam) -> dict:
    """The plan without the grasps ``robot`` cannot execute beside the bin and the camera (in ``rejections``)."""
    from ..drivers.reach import ArmReach, filter_reachable
    from ..errors import UsageError

    if T_base_world is None:
        raise UsageError("--robot needs --base-pose: where the bin's world lies in the robot's base frame")
    return filter_reachable(payload, ArmReach(robot, bin, T_base_world, T_world_cam=T_world_cam))


def _plan_on_server(args: argparse.Namespace) -> dict:
    """The same request from the same flags, answered by ``binpick serve`` at ``--server``."""
    from ..errors import UsageError
    from ..serve.client import PlanClient

    if args.bag:
        raise UsageError("--bag is read here, not by the server: give --depth and --intrinsics with --server")
    for flag, given in (
        ("--draw", args.draw),
        ("--view", args.view),
        ("--model", args.model != DEFAULT_MODEL),
        ("--backend", args.backend != "auto"),
        ("--threads", args.threads),
        ("--selection", args.selection != "greedy"),
        ("--base-pose", args.base_pose),
        ("--robot", args.robot),
    ):
        if given:
            raise UsageError(f"{flag} is chosen by the server (binpick serve); leave it out with --server")
    from ..camera.files import read_camera_file
    from ..frame import read_depth

    client = PlanClient(args.server, args.token)
    payload = client.plan_files(
        args.depth,
        args.depth_unit,
        args.intrinsics,
        color=args.color,
        pose=args.pose,
        bin=args.bin,
        gripper=args.gripper,
        mode=args.mode,
        grasps=args.grasps,
        session=args.session,
        fallback=args.fallback,
        lateral=args.lateral,
    )
    return {**payload, "camera_format": read_camera_file(args.intrinsics, read_depth(args.depth).shape).format}


def _plan_summary(payload: dict) -> str:
    """One line for people: the best grasp, or why there is none."""
    if payload["grasps"]:
        best = payload["grasps"][0]
        p = best["pose_world"]
        return (
            f"{len(payload['grasps'])} grasp(s); best: reward {best['reward']:.3f}, primitive {best['primitive']} "
            f"({best['width'] * 100:.1f} cm), world x={p['x']:.4f} y={p['y']:.4f} z={p['z']:.4f} m, "
            f"a={p['a']:.3f} b={p['b']:.3f} c={p['c']:.3f} rad; {payload['timing_ms']['overall']:.1f} ms"
            + ("" if best.get("collision_free", True) else "; the collision model says it touches something")
            + "".join(f"\nwarning: {w}" for w in payload.get("warnings", []))
        )
    if payload["rejections"] == {"bin_looks_empty": 1}:
        return (
            f"no grasp: the bin looks empty (its floor is seen and nothing on it stands "
            f"{payload['planner']['min_centre_height'] * 1000:.0f} mm high)"
        )
    hint = f"; {payload['hint']}" if payload.get("hint") else ""
    if payload["rejections"].get("too_shallow") and not payload["planner"].get("fallback"):
        hint += "; --fallback returns the best too-shallow candidates, marked relaxed"
    return f"no grasp found; rejections: {payload['rejections']}{hint}"
