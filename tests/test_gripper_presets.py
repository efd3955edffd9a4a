"""Gripper presets: valid geometry, loaded by name wherever a gripper file is taken, one-line refusals."""

import pytest

from binpick import config
from binpick.cell.coverage import outside_training
from binpick.cell.ranges import CellRanges
from binpick.cli.inputs import load_gripper
from binpick.errors import ConfigError
from binpick.gripper import ANY_GRIPPER_WIDTHS, Gripper
from binpick.gripper.presets import GRIPPER_PRESETS, PRESET_SOURCES, gripper_preset, is_preset_name
from binpick.workspace import Bin


def test_every_preset_has_a_source_and_round_trips_through_json(tmp_path):
    assert set(PRESET_SOURCES) == set(GRIPPER_PRESETS)
    for name, gripper in GRIPPER_PRESETS.items():
        path = tmp_path / f"{name}.json"
        config.save(gripper, path)
        assert load_gripper(str(path)) == gripper == load_gripper(name)


def test_the_datasheet_strokes_and_the_openings_each_gripper_plans_with():
    assert gripper_preset("franka-hand").max_stroke == 0.08
    assert gripper_preset("robotiq-2f-85").max_stroke == 0.085
    openable = {name: len(g.openable(ANY_GRIPPER_WIDTHS)) for name, g in GRIPPER_PRESETS.items()}
    assert openable == {"default": 5, "short-fingers": 5, "franka-hand": 5, "robotiq-2f-85": 5, "robotiq-2f-140": 6}
    assert gripper_preset("short-fingers").finger_length < Bin().wall_height < gripper_preset("default").finger_length


def test_real_fingers_thicker_than_the_randomized_training_are_warned_about():
    ranges = config.to_dict(CellRanges())
    assert outside_training(ranges, gripper_preset("default"), Bin()) == []
    # The Franka Hand's fingers are thicker and its palm (20 cm) reaches 4 cm past the open fingers.
    warned = outside_training(ranges, gripper_preset("franka-hand"), Bin())
    assert [w.split()[1] for w in warned] == ["finger_thickness", "palm"] and "palm overhang 0.04" in warned[1]
    warned = " ".join(outside_training(ranges, gripper_preset("robotiq-2f-140"), Bin()))
    assert "max_stroke" in warned and "finger_thickness" in warned


def test_an_unknown_name_is_one_line_listing_the_presets_and_a_path_is_a_file():
    with pytest.raises(ConfigError, match="unknown gripper preset 'franka'.*franka-hand.*robotiq-2f-140"):
        load_gripper("franka")
    assert not is_preset_name("my_gripper.json") and not is_preset_name("cells/franka") and is_preset_name("x")
    assert load_gripper(None) == Gripper()
