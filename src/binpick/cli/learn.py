"""``binpick learn`` (the self-supervised loop), ``binpick train`` (offline) and ``binpick validate``."""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

from .. import config
from ..lateral.config import ControllerMode
from ..model.architecture import ARCHITECTURES
from .output import emit, progress

__all__ = ["register"]


def register(subparsers) -> None:
    _register_learn(subparsers)
    _register_offline(subparsers)


def _register_learn(subparsers) -> None:
    learn = subparsers.add_parser("learn", help="start or resume a self-supervised learning run in the simulator")
    learn.add_argument("--out", required=True, help="run folder (the same command resumes an interrupted run)")
    learn.add_argument(
        "--config",
        help="LearnConfig JSON (schedule, network, training, objects; default: the "
        "run's own config.json when --out holds one, else the defaults)",
    )
    learn.add_argument("--attempts", type=int, help="stop after this many attempts (overrides the config)")
    learn.add_argument("--mode", choices=[m.value for m in ControllerMode], help="controller mode while collecting")
    learn.add_argument(
        "--workers",
        type=int,
        help="collector processes (0: collect and train alternately in one "
        "process, reproducible; N: N collectors, training beside them); may change on resume",
    )
    learn.add_argument(
        "--ray",
        nargs="?",
        const="local",
        metavar="ADDRESS",
        help="collect with Ray actors: on a local Ray instance, or on the cluster at ADDRESS (auto, ray://host:10001); "
        "--workers collectors; needs the extra 'ray'; may change on resume",
    )
    learn.add_argument(
        "--cell",
        metavar="MODULE:FUNCTION",
        help="learn on the cell this function returns (a binpick.cell.Cell with gripper and bin) instead of "
        "the simulator; e.g. binpick.cell.remote:from_env for a cell served over HTTP",
    )
    learn.add_argument("--json", action="store_true", help="print one JSON object at the end")
    learn.set_defaults(handler=run_learn)


def _register_offline(subparsers) -> None:
    """``train``, ``distill``, ``export`` and ``validate``: commands on a store or a checkpoint."""
    train = subparsers.add_parser("train", help="train a network from an attempt store")
    train.add_argument("--store", required=True, help="attempts.sqlite")
    train.add_argument("--out", required=True, help="checkpoint folder to write")
    train.add_argument("--architecture", default="fast", choices=sorted(ARCHITECTURES))
    train.add_argument("--channels", type=int, default=4, choices=[1, 4], help="4 = RGBD, 1 = depth only")
    train.add_argument("--rotations", type=int, default=12)
    train.add_argument("--aux-lateral", action="store_true", help="auxiliary head: the controller's b, c")
    train.add_argument("--aux-width", action="store_true", help="auxiliary head: the final gripper width")
    train.add_argument("--steps", type=int, default=2000)
    train.add_argument("--learning-rate", type=float, default=1e-4)
    train.add_argument("--limit", type=int, help="use only the first N attempts")
    train.add_argument("--seed", type=int, default=0)
    train.add_argument("--json", action="store_true")
    train.set_defaults(handler=run_train)

    distill = subparsers.add_parser("distill", help="train a smaller network to rate as a trained one does (speed)")
    distill.add_argument("--teacher", required=True, help="checkpoint folder or shipped model to imitate")
    distill.add_argument("--store", required=True, help="the attempts.sqlite whose crops it is shown")
    distill.add_argument("--out", required=True, help="checkpoint folder to write")
    distill.add_argument("--architecture", default="slim", choices=sorted(ARCHITECTURES))
    distill.add_argument("--steps", type=int, default=4000)
    distill.add_argument("--seed", type=int, default=0)
    distill.add_argument("--json", action="store_true")
    distill.set_defaults(handler=run_distill)

    export = subparsers.add_parser(
        "export", help="write model.onnx (and split.onnx) into a checkpoint folder (checked against torch)"
    )
    export.add_argument("checkpoint", help="checkpoint folder (weights.safetensors and model.json)")
    export.add_argument("--json", action="store_true")
    export.set_defaults(handler=run_export)

    validate = subparsers.add_parser("validate", help="check an attempt store (integrity, schema, images)")
    validate.add_argument("store")
    validate.add_argument("--export", help="also write all attempts as NumPy arrays to this .npz")
    validate.add_argument("--json", action="store_true")
    validate.set_defaults(handler=run_validate)


def _store_config(run: Path) -> dict | None:
    """The configuration recorded in a run's attempt store, if it has one."""
    if not (run / "attempts.sqlite").is_file():
        return None
    from ..data.store import AttemptStore

    with AttemptStore(run / "attempts.sqlite", readonly=True) as store:
        return store.get_meta("config")


def _learn_config(args: argparse.Namespace):
    """The run's LearnConfig: ``--config``, else the run's own on resume, else the defaults; then the options."""
    from ..learn.config import LearnConfig

    saved = Path(args.out) / "config.json"
    if args.config:
        learn_config = config.load(LearnConfig, args.config)
    elif saved.is_file():  # resuming: the run's own settings, unless --config names others
        learn_config = config.load(LearnConfig, saved)
    elif (recorded := _store_config(Path(args.out))) is not None:  # config.json lost: the store remembers
        learn_config = config.from_dict(LearnConfig, recorded, f"{args.out}/attempts.sqlite")
    else:
        learn_config = LearnConfig()
    overrides = {
        name: getattr(args, name)
        for name in ("attempts", "mode", "workers", "cell", "ray")
        if getattr(args, name) is not None
    }
    return dataclasses.replace(learn_config, **overrides)


def simulator_source(learn_config):
    """The simulator's cell source for a run (None with ``cell``: the loop imports the user's cell)."""
    if learn_config.cell is not None:
        return None
    from ..learn.config import simulator_settings
    from ..sim.cell_source import SimCellSource

    return SimCellSource(**simulator_settings(learn_config))


def run_learn(args: argparse.Namespace) -> int:
    from ..learn.loop import learn

    learn_config = _learn_config(args)
    summary = learn(Path(args.out), learn_config, simulator_source(learn_config), log=progress(args))
    emit(
        args,
        summary,
        f"done: {summary['attempts']} attempts, {summary['successes']} successes; newest model "
        f"{summary['newest_checkpoint']}",
    )
    return 0


def run_train(args: argparse.Namespace) -> int:
    from ..data.store import AttemptStore
    from ..learn.train import TrainConfig, train_network
    from ..learn.windows import windows_from_attempts
    from ..model.backend import write_onnx
    from ..model.checkpoint import ModelCard, save_checkpoint
    from ..model.inputs import InputConfig
    from ..model.network import architecture

    network_config = architecture(
        args.architecture, aux_lateral=args.aux_lateral, aux_width=args.aux_width, input_channels=args.channels
    )
    inputs = InputConfig(channels=args.channels)
    with AttemptStore(args.store, readonly=True) as store:
        store.validate()  # a store validate rejects is not trained on
        attempts = store.attempts()
        if args.limit:
            attempts = attempts[: args.limit]
    windows = windows_from_attempts(attempts, network_config.receptive_field, inputs)
    train_config = TrainConfig(learning_rate=args.learning_rate, steps=args.steps, seed=args.seed)
    network, report = train_network(windows, network_config, train_config, log=progress(args))
    card = ModelCard(
        network_config,
        inputs,
        rotations=args.rotations,
        provenance={"command": "binpick train", "store": str(args.store), "attempts": len(attempts), "train": report},
    )
    save_checkpoint(args.out, network, card)
    onnx = write_onnx(network, card, args.out)  # so that the deployment install can plan with it
    emit(
        args,
        {"checkpoint": str(args.out), "onnx": str(onnx) if onnx else None, **report},
        f"checkpoint {args.out}: validation BCE {report['validation_bce']:.4f}",
    )
    return 0


def run_distill(args: argparse.Namespace) -> int:
    from ..learn.distill import DistillConfig, distill
    from ..pretrained import model_folder

    settings = DistillConfig(architecture=args.architecture, steps=args.steps, seed=args.seed)
    folder, report = distill(model_folder(args.teacher), args.store, args.out, settings, log=progress(args))
    emit(
        args,
        {"checkpoint": str(folder), **report},
        f"wrote {folder}: validation logit MSE {report['validation_mse']:.4f}, "
        f"AUC {report['validation_auc_student']:.3f} (teacher {report['validation_auc_teacher']:.3f}), "
        f"{report['parameters_student']} parameters (teacher {report['parameters_teacher']})",
    )
    return 0


def run_validate(args: argparse.Namespace) -> int:
    from ..data.store import AttemptStore

    with AttemptStore(args.store, readonly=True) as store:
        report = store.validate()
        report["config"] = store.get_meta("config")  # the resolved settings it was collected with
        if args.export:
            report["export"] = str(store.export(args.export))
    emit(
        args,
        report,
        f"{args.store}: ok, {report['attempts']} attempts ({report['successes']} successes) "
        f"in {report['scenes']} scenes, schema version {report['schema_version']}",
    )
    return 0


def run_export(args: argparse.Namespace) -> int:
    from ..errors import UsageError
    from ..model.backend import write_onnx
    from ..model.checkpoint import SPLIT_ONNX_FILE, load_checkpoint

    network, card = load_checkpoint(args.checkpoint)
    path = write_onnx(network, card, args.checkpoint)
    if path is None:
        raise UsageError("exporting needs onnx and ONNX Runtime: pip install 'binpick[onnx]'")
    split = path.parent / SPLIT_ONNX_FILE
    payload = {"onnx": str(path), "split_onnx": str(split) if split.is_file() else None}
    written = f"{path} and {split.name}" if split.is_file() else str(path)
    emit(args, payload, f"wrote {written} (outputs match torch's)")
    return 0
