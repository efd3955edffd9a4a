"""The second simulator (PyBullet) behind the Cell protocol: real PyBullet physics and rendering, few objects."""

import math

import numpy as np
import pytest

pytest.importorskip("pybullet")

from binpick.bullet.cell import BulletCell, BulletConfig, held_out_objects  # noqa: E402
from binpick.cell.protocol import Cell, GraspCommand  # noqa: E402
from binpick.geometry import make_transform  # noqa: E402
from binpick.model.heuristic import HeightHeuristic  # noqa: E402
from binpick.planner import Planner, PlannerConfig  # noqa: E402


@pytest.fixture
def cell():
    cell = BulletCell(BulletConfig(), objects=held_out_objects()[:10])
    yield cell
    cell.close()


def test_a_scene_is_on_the_table_and_seen_from_above(cell):
    assert isinstance(cell, Cell) and len(held_out_objects()) == 100  # the held-out random_urdfs, 900-999
    assert cell.reset(3, 3) == cell.remaining() == 3
    frame = cell.observe()
    assert frame.depth.shape == (480, 640) and frame.valid_fraction == 1.0  # a renderer sees everything
    centre = frame.depth[200:280, 280:360]
    assert np.nanmin(frame.depth) < 0.6 - 0.02 and np.nanmax(frame.depth) == pytest.approx(
        0.6 / math.cos(0.0), abs=0.02
    )
    assert frame.camera.T_world_cam[2, 3] == pytest.approx(0.6) and np.isfinite(centre).all()


def test_nothing_to_grasp_fails_and_the_table_stops_the_approach(cell):
    cell.reset(4, 1)
    empty = cell.execute(GraspCommand(make_transform(np.eye(3), (0.13, 0.13, 0.01)), 0.07))
    assert empty.reward == 0 and empty.objects_lifted == 0 and empty.stop_height == 0.0
    into = cell.execute(GraspCommand(make_transform(np.eye(3), (0.13, 0.13, -0.03)), 0.07))
    assert into.reward == 0 and into.stop_height > 0.02  # stopped on the table, 3 cm short
    below = cell.execute(GraspCommand(make_transform(np.diag([1.0, -1.0, -1.0]), (0.0, 0.0, 0.02)), 0.07))
    assert below.reward == 0 and below.collisions == ("object",)  # the palm would start inside the table


@pytest.mark.parametrize("scene", ["pile", "packed"])
def test_the_planner_clears_a_small_pile(scene):
    cell = BulletCell(BulletConfig(scene=scene), objects=held_out_objects()[:10])
    cell.reset(5, 2)
    planner = Planner(HeightHeuristic(cell.gripper.primitive_widths), cell.gripper, cell.bin, PlannerConfig(grasps=1))
    rewards = []
    for _ in range(4):
        if not cell.remaining():
            break
        grasp = planner.plan(cell.observe()).grasps[0]
        rewards.append(cell.execute(GraspCommand(grasp.T_world_grasp, grasp.width, grasp.primitive)).reward)
    assert sum(rewards) >= 1 and cell.remaining() <= 1
    cell.close()
