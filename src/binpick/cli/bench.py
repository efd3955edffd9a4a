"""``binpick bench`` (Table I), ``binpick compare`` (paired planner variants) and ``binpick report``."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ..eval.bench import POLICIES
from ..eval.scenarios import SCENARIOS
from ..lateral.config import LATERAL_POLICIES
from .inputs import BACKEND_HELP, BACKENDS, load_bin, load_gripper
from .output import emit, progress

__all__ = ["register"]


def register(subparsers) -> None:
    _register_bench(subparsers)
    _register_compare(subparsers)
    report = subparsers.add_parser(
        "report", help="Markdown report with the paper's tables and figures from measured results"
    )
    report.add_argument("--results", default="results", help="results folder to read and write (default: results)")
    report.add_argument("--store", help="a 6-DoF run's attempts.sqlite: (re)compute the Fig. 6 data from it")
    report.add_argument(
        "--aux-store",
        help="a run's attempts.sqlite: (re)compute the Fig. 7 data from it (trains "
        "4 networks per size: minutes to hours)",
    )
    report.add_argument(
        "--aux-sizes", type=int, nargs="+", default=[1000, 3000, 9000], help="Fig. 7 training-set sizes"
    )
    report.add_argument("--aux-steps", type=int, default=1500, help="Fig. 7 optimizer steps per network")
    report.add_argument("--json", action="store_true")
    report.set_defaults(handler=run_report)


def _register_bench(subparsers) -> None:
    bench = subparsers.add_parser("bench", help="grasp rate of a named scenario in the simulator (paper Table I)")
    bench.add_argument("scenario", nargs="+", help=f"scenario name(s), or 'all': {', '.join(SCENARIOS)}")
    bench.add_argument(
        "--policy",
        nargs="+",
        default=["model"],
        choices=POLICIES,
        help="model (default), and/or the baselines random and heuristic",
    )
    bench.add_argument("--model", help="checkpoint folder or shipped model (default: the scenario's shipped model)")
    bench.add_argument("--seed", type=int, default=0, help="first episode's scene seed (default 0)")
    bench.add_argument("--attempts", type=int, default=100, help="at least this many attempts (default 100)")
    bench.add_argument("--objects", help="object set or a folder of meshes (default: the scenario's)")
    bench.add_argument("--gripper", help="gripper JSON or preset name replacing the scenario's")
    bench.add_argument("--bin", help="bin JSON replacing the default bin")
    bench.add_argument("--backend", default="auto", choices=BACKENDS, help=BACKEND_HELP)
    bench.add_argument("--rotations", type=int, help="rotations shown to the network (default: the model's)")
    bench.add_argument(
        "--lateral",
        default="model-based",
        choices=LATERAL_POLICIES,
        help="b and c from the controller (default) or from a learned-lateral model's variants",
    )
    bench.add_argument(
        "--robot", help="an arm (fr3, extra 'franka'): execute the first of five grasps it can reach, time each pick"
    )
    bench.add_argument("--base-pose", help="with --robot: T_base_world (JSON key T_base_world, or 4x4 text)")
    bench.add_argument("--arm-limits", default="panda", choices=["panda", "fr3"], help="joint limits timing the picks")
    bench.add_argument(
        "--arm-physics", action="store_true",
        help="with --robot: the arm's links move in the physics with the hand (simulated time, link contacts)",
    )  # fmt: skip
    bench.add_argument("--out", help="also write one JSON per scenario and policy into this folder")
    bench.add_argument("--json", nargs="?", const="-", help="write the JSON result to this file, or '-' for stdout")
    bench.set_defaults(handler=run_bench)


def _register_compare(subparsers) -> None:
    compare = subparsers.add_parser("compare", help="planner variants grasp by grasp on the same development scenes")
    compare.add_argument(
        "variants",
        nargs="+",
        metavar="VARIANT",
        help="LABEL[:KEY=VALUE,...], e.g. base planar:mode=planar upright:b_gain=0,c_gain=0; "
        "the first drives the episodes (see binpick.eval.compare)",
    )
    compare.add_argument(
        "--model", default="sim-6dof-v8", help="checkpoint folder or shipped model (default sim-6dof-v8)"
    )
    compare.add_argument(
        "--scenario",
        default="20-of-30",
        choices=list(SCENARIOS),
        help="the scenario whose cell, objects, n and m to use (default 20-of-30)",
    )
    compare.add_argument("--episodes", type=int, default=10, help="episodes (default 10)")
    compare.add_argument("--first-seed", type=int, default=5_100_000, help="first development scene seed")
    compare.add_argument("--objects", help="object set or mesh folder (default: the scenario's)")
    compare.add_argument("--remember", type=int, default=5, help="failed grasps each policy avoids (0: none)")
    compare.add_argument("--out", help="also write every attempt's outcomes and the resolved settings to this JSON")
    compare.add_argument("--json", action="store_true", help="print one JSON object")
    compare.set_defaults(handler=run_compare)


def _base_pose(args: argparse.Namespace):
    """``--base-pose`` as a nested (4, 4) list, or None."""
    from ..errors import UsageError
    from ..frame import read_transform

    if args.robot and not args.base_pose:
        raise UsageError("--robot needs --base-pose: where the cell's world lies in the robot's base frame")
    if not args.base_pose:
        return None
    return read_transform(args.base_pose, "T_base_world", "robot base pose", "world-to-base").tolist()


def _log_result(log, name: str, policy: str, result: dict) -> None:
    """The people's lines of one bench result."""
    log(
        f"{name} [{policy}]: grasp rate {100 * result['grasp_rate']:.1f} "
        f"+- {100 * result['standard_error']:.1f} % "
        f"({result['successes']}/{result['attempts']}, {result['episodes_run']} episodes, "
        f"declutter {100 * result['declutter_rate']:.1f} %, double picks {result['double_picks']}; "
        f"{result['seconds']:.0f} s)"
    )
    if "arm" in result:
        arm = result["arm"]
        log(
            f"  arm {arm['robot']} ({arm['limits']} limits): {arm['picks_per_hour_serial']:.0f} picks/h "
            f"({arm['picks_per_hour_overlapped']:.0f} planning during the place move), "
            f"rejected {arm['rejections']}"
        )
    if "physics" in result.get("arm", {}):
        physics = result["arm"]["physics"]
        log(
            f"  arm in the physics: {physics['picks_per_hour']:.0f} picks/h in simulated time, "
            f"{physics['executed_with_contact']} of {physics['executed']} executed grasps with an arm contact, "
            f"{physics['refused']} refused"
        )
    if result["not_dropped"] or result["lost_dropping"] or result["lost_picking"]:
        log(
            f"  objects: {result['not_dropped']} did not fit the bin (not dropped), {result['lost_dropping']} "
            f"fell out while dropping, {result['lost_picking']} while picking"
        )


def run_bench(args: argparse.Namespace) -> int:
    from ..errors import UsageError
    from ..eval.bench import BenchConfig
    from ..eval.bench import run_bench as bench

    names = list(SCENARIOS) if args.scenario == ["all"] else args.scenario
    unknown = [name for name in names if name not in SCENARIOS]
    if unknown:
        raise UsageError(f"unknown scenario(s) {unknown}; scenarios: {', '.join(SCENARIOS)} (or 'all')")
    gripper = load_gripper(args.gripper) if args.gripper else None
    bin = load_bin(args.bin) if args.bin else None
    stream = sys.stderr if args.json == "-" else sys.stdout
    log = lambda message: print(message, file=stream, flush=True)  # noqa: E731
    results = []
    for name in names:
        for policy in args.policy:
            settings = BenchConfig(
                name,
                policy,
                args.model,
                args.seed,
                args.attempts,
                args.objects,
                args.backend,
                args.rotations,
                args.lateral,
                args.robot,
                _base_pose(args),
                args.arm_limits,
                args.arm_physics,
            )
            result = bench(settings, log, gripper, bin)
            results.append(result)
            _log_result(log, name, policy, result)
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


def run_compare(args: argparse.Namespace) -> int:
    from ..eval.compare import CompareConfig
    from ..eval.compare import run_compare as compare

    settings = CompareConfig(
        tuple(args.variants), args.model, args.scenario, args.episodes, args.first_seed, args.objects, args.remember
    )
    result = compare(settings, log=progress(args))
    if args.out:
        Path(args.out).write_text(json.dumps(result, indent=1, default=str) + "\n")
    summary = result["summary"]
    lines = [
        f"{summary['scenes']} scenes on which every variant attempted a grasp (of {summary['attempts']})",
        f"{'variant':16s} {'grasp rate':>14s} {'vs ' + summary['variants'][0]['variant']:>22s} {'sign test p':>12s}",
    ]
    for row in summary["variants"]:
        rate = f"{row['successes']}/{row['scenes']} {100 * row['successes'] / max(row['scenes'], 1):.1f}%"
        against = f"+{row['wins']} / -{row['losses']}"
        lines.append(f"{row['variant']:16s} {rate:>14s} {against:>22s} {row['sign_test_p']:12.3f}")
    emit(args, {"summary": summary, "config": result["config"]}, "\n".join(lines))
    return 0


def run_report(args: argparse.Namespace) -> int:
    from ..eval.report import write_lateral_csv, write_report

    folder = Path(args.results)
    folder.mkdir(parents=True, exist_ok=True)
    log = progress(args)
    if args.store:
        log(f"Fig. 6 data from {args.store} -> {write_lateral_csv(args.store, folder / 'lateral.csv')}")
    if args.aux_store:
        from ..eval.aux_tasks import AuxTasksConfig, aux_task_rows, write_aux_tasks_csv

        rows = aux_task_rows(args.aux_store, AuxTasksConfig(tuple(args.aux_sizes), args.aux_steps), log=log)
        log(f"Fig. 7 data from {args.aux_store} -> {write_aux_tasks_csv(rows, folder / 'aux_tasks.csv')}")
    path = write_report(folder, log=log)
    emit(args, {"report": str(path)}, f"report: {path}")
    return 0
