"""Warnings for cells outside a model's training ranges (binpick.cell.coverage)."""

import math
import warnings

import numpy as np
import pytest

from binpick import config
from binpick.camera import Camera, D435_640x480, look_at
from binpick.cell.coverage import camera_outside_training, outside_training
from binpick.cell.ranges import CellRanges
from binpick.gripper import Gripper
from binpick.workspace import Bin

RANGES = config.to_dict(CellRanges())


def test_a_cell_inside_the_ranges_gives_no_warning():
    assert outside_training(RANGES, Gripper(), Bin()) == []
    assert outside_training(None, Gripper(finger_length=0.5), Bin()) == []  # a card without ranges
    assert outside_training(RANGES, Gripper(), Bin(wall_height=0.0)) == []  # tables were drawn


def test_each_part_outside_is_named_with_its_value_and_range():
    found = outside_training(RANGES, Gripper(finger_length=0.25, max_stroke=0.2), Bin((1.0, 0.3), 0.3))
    text = "; ".join(found)
    for part in ("finger_length 0.25", "max_stroke 0.2", "bin side 1", "wall height 0.3"):
        assert part in text
    assert len(found) == 4
    assert outside_training({**RANGES, "table_fraction": 0.0}, Gripper(), Bin(wall_height=0.0))  # no tables drawn


def test_camera_distance_and_tilt_against_the_ranges():
    bin = Bin()
    above = look_at([0, 0, 0.8], [0, 0, 0])
    assert camera_outside_training(RANGES, above, bin) == []
    near = camera_outside_training(RANGES, look_at([0, 0, 0.2], [0, 0, 0]), bin)
    assert len(near) == 1 and near[0].startswith("camera distance 0.2")
    steep = camera_outside_training(RANGES, look_at([0, -0.8 * math.sin(1.0), 0.8 * math.cos(1.0)], [0, 0, 0]), bin)
    assert len(steep) == 1 and steep[0].startswith("camera tilt 1")


def test_the_planner_warns_and_reports_what_lies_outside(monkeypatch):
    from dataclasses import replace

    from binpick.model.heuristic import HeightHeuristic
    from binpick.planner import Planner
    from binpick.synthetic import Box, SyntheticScene

    model = HeightHeuristic(Gripper().primitive_widths)
    model.card = replace(model.card, provenance={**model.card.provenance, "cells": RANGES})
    scene = SyntheticScene(Bin(), (Box((0.0, 0.0, 0.02), (0.02, 0.015, 0.02)),))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        inside = Planner(model, Gripper(), scene.bin)
    with pytest.warns(UserWarning, match="finger_length 0.2"):
        outside = Planner(model, Gripper(finger_length=0.2), scene.bin)
    frame = scene.render(Camera(D435_640x480, look_at([0, 0, 0.5], [0, 0, 0])))
    assert inside.plan(frame).warnings == []
    assert any("finger_length" in w for w in outside.plan(frame).to_dict()["warnings"])
    assert np.isfinite(outside.plan(frame).timing_ms["overall"])
