"""Real frames of empty totes (ARC 2017, RealSense SR300, ``../shared/realdata``): a grasp there
holds nothing.  Their bare floor's depth noise rises 5-8 mm in patches; with
``LateralConfig.min_held_height`` no grasp comes back, while the frames with objects keep theirs.
(These frames chose the 8 mm: a regression test, not a measurement on unseen data.)"""

from dataclasses import replace
from pathlib import Path

import pytest

from binpick import config
from binpick.frame import load_frame
from binpick.gripper import Gripper
from binpick.lateral import LateralConfig
from binpick.model.backend import load_reward_model
from binpick.planner import Planner, PlannerConfig
from binpick.planner.card import card_controller
from binpick.workspace import Bin

REALDATA = Path(__file__).resolve().parents[1] / ".." / "shared" / "realdata" / "arc"
FIXTURES = Path(__file__).resolve().parent / "data"

pytestmark = [
    pytest.mark.slow,  # four plans of real frames with the shipped model: the slow tier
    pytest.mark.realdata,
    pytest.mark.skipif(not REALDATA.is_dir(), reason="../shared/realdata is not here"),
]


def _plan(kind: str, camera: int, min_held_height: float):
    stem = REALDATA / "parallel-jaw-grasping_"
    frame = load_frame(
        stem.with_name(stem.name + f"{kind}-{camera}.depth.png"),
        stem.with_name(stem.name + f"camera-{camera}.intrinsics.txt"),
        "0.1mm",
        stem.with_name(stem.name + f"{kind}-{camera}.color.png"),
        stem.with_name(stem.name + f"camera-{camera}.pose.txt"),
    )
    model = load_reward_model("sim-6dof-v8", "auto", Gripper())
    lateral = replace(card_controller(model.card) or LateralConfig(), min_held_height=min_held_height)
    bin = config.load(Bin, FIXTURES / f"arc_camera{camera}_bin.json")
    with pytest.warns(UserWarning):  # the hand-fitted tote lies outside v8's one cell
        planner = Planner(model, Gripper(), bin, PlannerConfig(lateral=lateral))
    return planner.plan(frame)


@pytest.mark.parametrize("camera", [0, 1])
def test_no_grasp_on_an_empty_tote(camera):
    assert _plan("background", camera, 0.0).grasps  # without the check: grasps on bare floor
    assert _plan("background", camera, 0.008).grasps == []


@pytest.mark.parametrize("camera", [0, 1])
def test_the_objects_are_still_grasped(camera):
    assert len(_plan("input", camera, 0.008).grasps) == 5
