"""Benchmark: the whole network in one ONNX Runtime session with intra-op threads, against one
single-threaded session per core rating the candidate boxes (or batch chunks) concurrently.

Run:  python benchmarks/bench_onnx_sessions.py [--repeats 20] [--model sim-6dof-v8] [--json]

Plans the frames of ``binpick timing`` (``small``: the paper's bin, 20 objects; ``large``: 0.6 x
0.4 m, 30 objects) with the shipped model, 6-DoF, side by side in one process, the planners taking
turns (:func:`binpick.eval.timing._time_planners`):
- ``intra-op``: the whole network on each rotation's candidate box, one after another, in one
  session whose operators use every core (the dense backend of 0.3.0 before this change);
- ``per-core``: the same boxes rated concurrently, one single-threaded session per core
  (:class:`binpick.model.backend.OnnxBackend` now);
- ``full-grid intra-op`` / ``full-grid chunks``: every cell rated, the batch of rotations in one
  run with intra-op threads (what ``OnnxBackend`` does with a batch), or split into one chunk per
  core rated concurrently on the per-core sessions (measured 2-3 % slower, so not adopted);
- ``split``: the model as ``binpick plan`` runs it (the split network where it pays).
Reports the median and interquartile range of each part [ms].
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from binpick.camera import Camera, D435_640x480, look_at
from binpick.eval.timing import FRAMES, _time_planners
from binpick.gripper import Gripper
from binpick.model.backend import OnnxBackend, RewardModel, _onnx_session, load_model
from binpick.model.checkpoint import ONNX_FILE
from binpick.planner import Planner, PlannerConfig
from binpick.pretrained import model_folder
from binpick.synthetic import SyntheticScene


class IntraOpBackend:
    """The whole network in one session with intra-op threads (every core), no concurrent map."""

    def __init__(self, path):
        self.session = _onnx_session(path, None)
        self.device = self.session.get_providers()[0]
        self._input = self.session.get_inputs()[0].name

    def __call__(self, batch: np.ndarray) -> np.ndarray:
        return self.session.run(None, {self._input: np.ascontiguousarray(batch, dtype=np.float32)})[0]


class ChunkedBackend:
    """A batch split into one chunk per core, rated concurrently on single-threaded sessions."""

    def __init__(self, backend: OnnxBackend):
        self.sessions, self.device = backend.sessions, backend.device
        self._input = backend.session.get_inputs()[0].name

    def __call__(self, batch: np.ndarray) -> np.ndarray:
        chunks = np.array_split(np.ascontiguousarray(batch, dtype=np.float32), min(self.sessions.workers, len(batch)))
        return np.concatenate(self.sessions.map(lambda chunk: self.sessions.run({self._input: chunk}), chunks))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=20)
    parser.add_argument("--model", default="sim-6dof-v8")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    folder = model_folder(args.model)
    shipped = load_model(folder, "onnx")
    intra_op = RewardModel(IntraOpBackend(folder / ONNX_FILE), shipped.card)
    per_core = RewardModel(shipped.backend, shipped.card)
    models = {
        "intra-op": (intra_op, True),
        "per-core": (per_core, True),
        "full-grid intra-op": (intra_op, False),
        "full-grid chunks": (RewardModel(ChunkedBackend(shipped.backend), shipped.card), False),
        "split": (shipped, True),
    }
    gripper, report = Gripper(), {"model": args.model, "repeats": args.repeats, "frames": {}}
    for frame_name, (bin, count, height) in FRAMES.items():
        scene = SyntheticScene.random(np.random.default_rng(0), count, bin)
        frame = scene.render(Camera(D435_640x480, look_at((0.0, 0.0, height), (0.0, 0.0, 0.0))))
        planners = {
            name: Planner(model, gripper, bin, PlannerConfig(grasps=1, rate_candidates_only=only))
            for name, (model, only) in models.items()
        }
        rows = _time_planners(planners, frame, args.repeats)
        report["frames"][frame_name] = {
            name: {part: row[part] for part in ("overall", "inference")} for name, row in rows.items()
        }
        for name, row in rows.items():
            print(
                f"{frame_name:5s} {name:20s} overall {row['overall']['median']:6.1f} ms  "
                f"inference {row['inference']['median']:6.1f} ms"
            )
    if args.json:
        print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
