"""A contract over every benchmark scenario: its cell builds, its frame is a valid RGBD frame of the
bin with every object in it, and the planner returns grasps or says why there are none."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from binpick.eval.scenarios import SCENARIOS, scenario_cell  # noqa: E402
from binpick.model.backend import load_model  # noqa: E402
from binpick.planner import Planner, PlannerConfig  # noqa: E402
from binpick.pretrained import DEFAULT_FOR_KIND, model_folder  # noqa: E402

SEED = 7
"""A benchmark scene seed; nothing is executed, so no benchmark number depends on it."""


@pytest.fixture(scope="module")
def models():
    return {kind: load_model(model_folder(name)) for kind, name in DEFAULT_FOR_KIND.items()}


@pytest.mark.slow  # 16 scenes built and planned: the slow tier
@pytest.mark.parametrize("name", SCENARIOS)
def test_every_scenario_builds_observes_and_plans(name, models):
    scenario = SCENARIOS[name]
    cell, planning_bin = scenario_cell(scenario, SEED)
    # Now and then a dropped object bounces out while the scene settles (20 of 30, seeds 0-11: two
    # scenes lose one with MuJoCo 4.1 and with 4.2, not the same two; a held-out tray is lower than
    # ours): it must be counted as lost, and at most two may go.
    assert cell.remaining() + cell.state.lost == scenario.m, "an object left the bin without being counted as lost"
    assert cell.remaining() >= scenario.m - 2, "objects left the bin while the scene settled"
    frame = cell.observe()
    valid = np.isfinite(frame.depth)
    assert frame.depth.shape == (frame.camera.intrinsics.height, frame.camera.intrinsics.width)
    assert valid.mean() > 0.5 and (frame.depth[valid] > 0).all()
    assert frame.color is not None and frame.color.dtype == np.uint8 and frame.color.shape[:2] == frame.depth.shape
    planner = Planner(models[scenario.model_kind], cell.config.gripper, planning_bin, PlannerConfig(mode=scenario.mode))
    result = planner.plan(frame)
    assert result.grasps or result.rejections, "no grasp and no reason"
    for grasp in result.grasps:
        assert np.isfinite(grasp.T_world_grasp).all()
        assert planning_bin.contains(grasp.T_world_grasp[None, :3, 3], margin=0.005).all()
        if scenario.mode == "planar":
            assert grasp.pose_plane.b == 0.0 and grasp.pose_plane.c == 0.0
