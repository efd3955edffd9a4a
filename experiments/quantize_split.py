"""The 8-bit split network of a model folder, calibrated on the planner's own feeds.

    MUJOCO_GL=egl python experiments/quantize_split.py src/binpick/pretrained/sim-6dof-v8

Plans one frame of each calibration scene (seeds 9,700,000-005 of 20-of-30, held-out-20-of-30,
camera-tilt and 5-of-20: none a development or benchmark seed), records every feed the planner
gives the split network (``split.onnx``), and writes ``split.int8.onnx`` beside it with its SHA-256
in the card (:func:`binpick.model.quantize.quantize_split`).  Shipped only after the paired
comparison of docs/experiments.md, "An int8 split network".
"""

from __future__ import annotations

import argparse

import numpy as np

from binpick.eval.scenarios import SCENARIOS, scenario_cell
from binpick.model.backend import OnnxSplit, load_model
from binpick.model.quantize import quantize_split
from binpick.planner import Planner, PlannerConfig

ROWS = ("20-of-30", "held-out-20-of-30", "camera-tilt", "5-of-20")
SEEDS = range(9_700_000, 9_700_006)


def calibration_feeds(folder) -> list[dict]:
    """Every split-network feed of one plan per calibration scene, with the folder's 32-bit network."""
    feeds = []
    model = load_model(folder, "onnx")
    run = OnnxSplit.__call__

    def recorded(self, window, indices):
        feed = {self._names[0]: np.ascontiguousarray(window, dtype=np.float32)}
        feed.update({name: np.asarray(index, dtype=np.int64) for name, index in zip(self._names[1:], indices)})
        feeds.append(feed)
        return run(self, window, indices)

    OnnxSplit.__call__ = recorded
    try:
        for row in ROWS:
            for seed in SEEDS:
                cell, planning_bin = scenario_cell(SCENARIOS[row], seed)
                settings = PlannerConfig(mode=SCENARIOS[row].mode, grasps=1)
                Planner(model, cell.gripper, planning_bin, settings).plan(cell.observe())
    finally:
        OnnxSplit.__call__ = run
    return feeds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", help="a model folder with split.onnx")
    args = parser.parse_args()
    feeds = calibration_feeds(args.folder)
    print(f"{len(feeds)} feeds; wrote {quantize_split(args.folder, feeds)}")


if __name__ == "__main__":
    main()
