"""The FR3 executing grasps in the simulator's physics: links where the arm's model puts them, unseen by
the camera, timed at the joint limits, and every contact they make counted."""

import numpy as np
import pytest

from binpick.drivers.cycle import PANDA_LIMITS, JointMotion

pytest.importorskip("mujoco")
pytest.importorskip("mink")
pytest.importorskip("franky_sim")

from binpick.cell import GraspCommand  # noqa: E402
from binpick.drivers.arm_physics import LINK_PREFIX, ArmCarrier  # noqa: E402
from binpick.drivers.reach import ArmReach  # noqa: E402
from binpick.geometry import make_transform  # noqa: E402
from binpick.sim.scene import SimConfig  # noqa: E402
from binpick.sim.world import SimCell  # noqa: E402

pytestmark = pytest.mark.slow
BASE = make_transform(np.eye(3), (0.5, 0.0, 0.0))  # the bin's centre 0.5 m ahead of the base


def _arm_cell(count=3, seed=5, base=BASE, backend="auto"):
    cell = SimCell(SimConfig(camera_backend=backend), count=count, seed=seed)
    reach = ArmReach("fr3", cell.bin, base)
    carrier = ArmCarrier(reach, base, PANDA_LIMITS)
    cell.attach_carrier(carrier)
    return cell, carrier, reach


def _grasp_at_an_object(cell) -> GraspCommand:
    position = cell.object_position(0)
    return GraspCommand(make_transform(np.eye(3), position), 0.06)  # from above: the grasp's z is the world's


def test_the_links_lie_where_the_arm_model_puts_them():
    cell, carrier, reach = _arm_cell()
    mujoco = reach.mujoco
    q = reach.home.copy()
    q[:7] += np.array([0.4, -0.3, 0.2, -0.4, 0.3, 0.2, -0.5])
    carrier._place_links(cell, q)
    mujoco.mj_forward(cell.model, cell.data)
    reach.data.qpos[:] = q
    mujoco.mj_forward(reach.model, reach.data)
    T_world_base = np.linalg.inv(BASE)
    for k in range(8):
        ours = mujoco.mj_name2id(cell.model, mujoco.mjtObj.mjOBJ_GEOM, f"{LINK_PREFIX}{k}")
        theirs = mujoco.mj_name2id(reach.model, mujoco.mjtObj.mjOBJ_GEOM, f"fr3_link{k}_collision")
        expected = T_world_base[:3, :3] @ reach.data.geom_xpos[theirs] + T_world_base[:3, 3]
        assert np.allclose(cell.data.geom_xpos[ours], expected, atol=1e-9)
        rotation = T_world_base[:3, :3] @ reach.data.geom_xmat[theirs].reshape(3, 3)
        assert np.allclose(cell.data.geom_xmat[ours].reshape(3, 3), rotation, atol=1e-9)


@pytest.mark.parametrize("backend", ["auto", "raycast"])
def test_the_camera_does_not_see_the_arm(backend):
    cell, carrier, reach = _arm_cell(backend=backend)
    mujoco = reach.mujoco
    low = reach.solve(reach.home, BASE @ make_transform(np.eye(3), (0.0, 0.0, 0.15)))  # the hand over the bin
    carrier._place_links(cell, low)
    mujoco.mj_forward(cell.model, cell.data)
    camera = cell.camera.camera
    link7 = cell.data.geom_xpos[mujoco.mj_name2id(cell.model, mujoco.mjtObj.mjOBJ_GEOM, f"{LINK_PREFIX}7")]
    pixel, depth = camera.project(link7[None])
    height, width = camera.intrinsics.shape
    assert depth[0] > 0 and 0 <= pixel[0, 0] < width and 0 <= pixel[0, 1] < height  # link 7 in the view
    origin = camera.T_world_cam[:3, 3]
    hit = np.zeros(1, dtype=np.int32)
    mujoco.mj_ray(cell.model, cell.data, origin, link7 - origin, None, 1, -1, hit)  # every group: it is there
    assert cell.model.geom(hit[0]).name.startswith(LINK_PREFIX)
    cell._noise_rng = np.random.default_rng(0)
    over = cell.observe().depth
    cell._noise_rng = np.random.default_rng(0)
    carrier._place_links(cell, carrier.place)  # out of the camera's view
    mujoco.mj_forward(cell.model, cell.data)
    assert np.array_equal(over, cell.observe().depth, equal_nan=True)


def test_a_grasp_is_executed_by_the_arm_and_timed_in_simulated_time():
    cell, carrier, reach = _arm_cell()
    start = carrier.posture.copy()
    outcome = cell.execute(_grasp_at_an_object(cell))
    report = outcome.details["arm"]
    assert report["refused"] is None and list(report["phases_s"]) == [
        "to_pre_grasp",
        "approach",
        "close",
        "lift",
        "to_place",
    ]
    to_pre_grasp = JointMotion.between(start, carrier._pre_grasp, PANDA_LIMITS).duration
    assert abs(report["phases_s"]["to_pre_grasp"] - to_pre_grasp) <= 2 * cell.config.timestep
    assert np.allclose(carrier.posture, carrier.place) and carrier.reports == [report]


def test_a_grasp_out_of_the_arms_reach_is_refused_and_nothing_moves():
    cell, carrier, _ = _arm_cell(base=make_transform(np.eye(3), (2.0, 0.0, 0.0)))
    before = [cell.object_position(i) for i in range(3)]
    outcome = cell.execute(_grasp_at_an_object(cell))
    assert outcome.reward == 0 and outcome.details["refused"].startswith("unreachable")
    assert all(np.array_equal(cell.object_position(i), p) for i, p in enumerate(before))


def test_an_object_in_the_arms_way_is_pushed_and_counted():
    cell, carrier, reach = _arm_cell(count=2)
    command = _grasp_at_an_object(cell)
    assert carrier.refuse(cell, command) is None
    # Float object 1 where link 5 passes halfway to the pre-grasp posture; without it no link touches anything.
    assert carrier.reports == []
    motion = JointMotion.between(carrier.posture, carrier._pre_grasp, PANDA_LIMITS)
    halfway = motion.at(0.5 * motion.duration)
    link5 = np.linalg.inv(BASE) @ reach.kinematics(halfway)[0][5]
    cell.place_object(1, link5[:3, 3], settle=False)
    cell.model.body_gravcomp[cell._object_bodies[1]] = 1.0
    cell.state.in_pick_bin[1] = False  # not in the bin: the pre-grasp pose stays where it was
    outcome = cell.execute(command)
    contacts = outcome.details["arm"]["contacts"]
    assert any(c.startswith("link") and c.endswith("touches the object (to_pre_grasp)") for c in contacts), contacts
    assert not np.allclose(cell.object_position(1), link5[:3, 3], atol=0.01)  # the link pushed it away


def test_the_arm_waits_aside_while_a_scene_is_dropped_into_the_bin():
    plain = SimCell(count=20, seed=0)
    cell, carrier, _ = _arm_cell(count=20, seed=0)
    assert np.allclose(carrier.posture, carrier.place)
    assert cell.state.lost_dropping == plain.state.lost_dropping
    moved = [np.linalg.norm(cell.object_position(i) - plain.object_position(i)) for i in range(20)]
    assert max(moved) < 1e-6  # the links, far from the bin, change nothing in the drop
