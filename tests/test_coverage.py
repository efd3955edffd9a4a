"""Warnings for cells outside a model's training ranges (binpick.cell.coverage)."""

import math
import warnings

import numpy as np
import pytest

from binpick import config
from binpick.camera import Camera, D435_640x480, look_at
from binpick.cell.coverage import NO_RANGES, camera_outside_training, coverage_checks, outside_training
from binpick.cell.ranges import CellRanges, one_cell_ranges
from binpick.gripper import Gripper
from binpick.workspace import Bin

RANGES = config.to_dict(CellRanges())


def test_a_cell_inside_the_ranges_gives_no_warning():
    assert outside_training(RANGES, Gripper(), Bin()) == []
    assert outside_training(None, Gripper(finger_length=0.5), Bin()) == []  # a card without ranges
    assert outside_training(RANGES, Gripper(), Bin(wall_height=0.0)) == []  # tables were drawn
    assert outside_training(RANGES, Gripper(), Bin(wall_height=0.0, wall_thickness=0.0)) == []  # no walls, no thickness


def test_each_part_outside_is_named_with_its_value_and_range():
    found = outside_training(RANGES, Gripper(finger_length=0.25, max_stroke=0.2), Bin((1.0, 0.3), 0.3))
    text = "; ".join(found)
    # the palm (0.06 m half-length) no longer reaches past the 0.2 m stroke: an overhang never drawn
    for part in ("finger_length 0.25", "max_stroke 0.2", "palm overhang -0.05", "bin side 1", "wall height 0.3"):
        assert part in text
    assert len(found) == 5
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


def test_the_pixel_size_on_the_floor_is_checked_against_the_sensors_drawn():
    above = look_at([0, 0, 0.8], [0, 0, 0])
    assert camera_outside_training(RANGES, above, Bin(), focal_length=D435_640x480.fx) == []  # 2.1 mm
    coarse = camera_outside_training(RANGES, above, Bin(), focal_length=100.0)  # 8 mm: a 160-pixel-wide sensor
    assert len(coarse) == 1 and coarse[0].startswith("pixel size on the floor 8 mm")


def test_a_one_cell_model_is_checked_against_its_one_cell():
    ranges = one_cell_ranges(Gripper(), Bin(), camera_distance=0.45, camera_tilt=0.0, pixel_size=0.45 / 386.0)
    checks = ["gripper", "palm overhang", "bin", "camera distance", "camera tilt", "pixel size"]
    assert coverage_checks(ranges) == checks and coverage_checks(None) == []
    assert outside_training(ranges, Gripper(), Bin()) == []
    assert outside_training(ranges, Gripper(finger_length=0.105), Bin()) == []  # within 10 % of the value
    found = outside_training(ranges, Gripper().with_short_fingers(), Bin((0.5, 0.39), 0.12))
    assert any("finger_length 0.04 m outside the trained 0.1-0.1 m" in f for f in found)
    assert any("bin side 0.5" in f for f in found) and any("wall height 0.12" in f for f in found)
    camera = look_at([0, -0.45 * math.sin(0.03), 0.45 * math.cos(0.03)], [0, 0, 0])  # 1.7 degrees off: no warning
    assert camera_outside_training(ranges, camera, Bin(), focal_length=386.0) == []
    tilted = look_at([0, -0.45 * math.sin(0.4), 0.45 * math.cos(0.4)], [0, 0, 0])
    assert camera_outside_training(ranges, tilted, Bin(), focal_length=386.0)[0].startswith("camera tilt 0.4")


def test_a_plan_says_which_checks_ran_and_when_none_could():
    from binpick.model.heuristic import HeightHeuristic
    from binpick.planner import Planner
    from binpick.synthetic import Box, SyntheticScene

    scene = SyntheticScene(Bin(), (Box((0.0, 0.0, 0.02), (0.02, 0.015, 0.02)),))
    frame = scene.render(Camera(D435_640x480, look_at([0, 0, 0.5], [0, 0, 0])))
    bare = Planner(HeightHeuristic(Gripper().primitive_widths), Gripper(), scene.bin).plan(frame).to_dict()
    assert bare["coverage_checked"] == [] and NO_RANGES in bare["warnings"]
