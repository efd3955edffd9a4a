"""The MuJoCo world: scene contracts over object sets and finger variants, and grasp physics."""

import math
import warnings

import numpy as np
import pytest

pytest.importorskip("mujoco")  # binpick.sim (and conftest.py) set MUJOCO_GL before mujoco is imported

from binpick.cell import Cell, GraspCommand  # noqa: E402
from binpick.geometry import Pose  # noqa: E402
from binpick.gripper import Gripper  # noqa: E402
from binpick.lateral import LateralController  # noqa: E402
from binpick.ortho import OrthoSpec, render_depth  # noqa: E402
from binpick.sim.objects import MeshError, ObjectSet, ObjectSpec, Part, load_mesh_object, object_set  # noqa: E402
from binpick.sim.scene import DepthNoise, SimConfig  # noqa: E402
from binpick.sim.world import SimCell  # noqa: E402

EXACT = SimConfig(noise=DepthNoise(enabled=False))
SHORT = SimConfig(gripper=Gripper().with_short_fingers(), noise=DepthNoise(enabled=False))
FLOOR = EXACT.T_world_bin[2, 3]


def one_box(half=(0.02, 0.015, 0.02)) -> ObjectSet:
    return ObjectSet("one-box", fixed=(ObjectSpec("box", "box", (Part("box", half),), density=600.0),))


def grasp(x, y, z, a=0.0, b=0.0, c=0.0, width=0.07):
    return GraspCommand.from_pose(Pose(x, y, z, a, b, c), width)


@pytest.fixture(scope="module")
def mesh_folder(tmp_path_factory):
    trimesh = pytest.importorskip("trimesh")
    folder = tmp_path_factory.mktemp("meshes")
    trimesh.creation.box((0.04, 0.03, 0.04)).export(folder / "block.stl")
    trimesh.creation.cylinder(radius=0.015, height=0.05).export(folder / "can.obj")
    return folder


@pytest.mark.slow  # 8 scenes built and settled
@pytest.mark.parametrize("config", [EXACT, SHORT], ids=["normal-fingers", "short-fingers"])
@pytest.mark.parametrize("objects", ["train", "test", "flat", "meshes"])
def test_scene_contract(config, objects, mesh_folder):
    source = mesh_folder if objects == "meshes" else objects
    cell = SimCell(config, source, count=6, seed=5)
    assert isinstance(cell, Cell)
    assert cell.state.settle_steps < int(3.0 / config.timestep)  # settled within the step cap
    assert cell.state.lost == 0 and cell.remaining() == 6  # every object starts inside the bin
    for i in range(6):
        assert cell.bin.contains(cell.object_position(i)[None])[0]
    frame = cell.observe()
    valid = np.isfinite(frame.depth)
    assert valid.mean() > 0.95 and (frame.depth[valid] > 0.2).all() and (frame.depth[valid] < 0.6).all()
    again = SimCell(config, source, count=6, seed=5)
    np.testing.assert_array_equal(
        [again.object_position(i) for i in range(6)], [cell.object_position(i) for i in range(6)]
    )


def test_train_and_test_objects_never_overlap():
    rng = np.random.default_rng(0)
    train = {o.name for o in object_set("train").sample(rng, 3000)}
    test = object_set("test").sample(rng, 3000)
    assert not train & {o.name for o in test}
    assert {"cross", "dumbbell", "wedge"} & {o.family for o in test}  # unknown families appear


def test_dense_clutter_settles_inside_the_bin():
    cell = SimCell(EXACT, "train", count=30, seed=1)
    assert cell.remaining() + cell.state.lost == 30
    assert cell.state.lost <= 1  # counted, not hidden
    assert cell.state.settle_steps < int(3.0 / EXACT.timestep)


def test_an_object_that_fell_out_while_dropping_is_dropped_again_inside_the_bin():
    cell = SimCell(EXACT, "train", count=4, seed=2)
    outside = cell.config.T_world_bin[:3, 3] + np.array([0.0, 0.5 * cell.bin.inner_size[1] + 0.15, 0.05])
    cell.place_object(1, outside)  # on the table beside the bin, as an object that bounced out
    assert not cell._inside_pick_bin(1)
    cell._drop_escaped_again(np.random.default_rng(0))
    assert all(cell._inside_pick_bin(i) for i in range(4))
    cell._remove_escaped()
    assert cell.state.lost == 0 and cell.remaining() == 4


def test_camera_matches_the_ray_cast_oracle():
    gl = SimCell(EXACT, "train", count=8, seed=2)
    if gl.camera.backend != "opengl":
        pytest.skip("no OpenGL context on this machine")
    ray = SimCell(SimConfig(noise=DepthNoise(enabled=False), camera_backend="raycast"), "train", count=8, seed=2)
    a, b = gl.observe().depth, ray.observe().depth
    both = np.isfinite(a) & np.isfinite(b)
    assert both.mean() > 0.99
    difference = np.abs(a[both] - b[both])
    assert np.percentile(difference, 99) < 2e-4  # the same surfaces (GL tessellates curved ones) ...
    assert (difference > 1e-3).mean() < 0.005  # ... except pixels on depth edges, rasterised differently


def test_noise_model_adds_noise_and_holes():
    exact = SimCell(EXACT, "train", count=10, seed=3).observe().depth
    noisy = SimCell(SimConfig(), "train", count=10, seed=3).observe().depth
    both = np.isfinite(exact) & np.isfinite(noisy)
    assert 1 - np.isfinite(noisy).mean() > 0.005  # holes at edges, shadows and random dropout
    error = noisy[both] - exact[both]
    assert 0.0003 < error.std() < 0.003 and abs(error.mean()) < 1e-4


def _box_cell(config=EXACT, **kwargs) -> SimCell:
    return SimCell(config, one_box(**kwargs), count=1, seed=0)


def test_top_down_grasp_centred_on_a_single_box_succeeds():
    cell = _box_cell()
    x, y, z = cell.object_position(0)
    outcome = cell.execute(grasp(x, y, max(z - 0.01, FLOOR + 0.004), a=0.0, width=0.07))
    assert outcome.reward == 1 and outcome.object_id == "box"
    assert 0.035 < outcome.final_width < 0.045  # the box is 4 cm along the jaws
    assert cell.remaining() == 0
    assert not outcome.unstable and outcome.collisions in ((), ("object",))


def test_grasp_in_empty_space_fails():
    cell = _box_cell()
    x, y, _ = cell.object_position(0)
    outcome = cell.execute(grasp(-np.sign(x) * 0.08 or 0.08, -np.sign(y) * 0.05 or 0.05, FLOOR + 0.004, width=0.04))
    assert outcome.reward == 0 and outcome.final_width < 0.002 and cell.remaining() == 1


def test_stroke_narrower_than_the_object_fails():
    cell = _box_cell()
    x, y, z = cell.object_position(0)
    outcome = cell.execute(grasp(x, y, max(z - 0.01, FLOOR + 0.004), a=0.0, width=0.025))  # box: 4 cm
    assert outcome.reward == 0
    assert outcome.stop_height > 0.005  # the fingers landed on the box's top
    assert "object" in outcome.collisions


def _held(spec: ObjectSpec, centre_height: float, quat, tcp_height: float, a: float = 0.0) -> bool:
    """Grasp ``spec``, resting at the bin centre, with the fingertips at ``tcp_height`` above the floor."""
    cell = SimCell(EXACT, ObjectSet("one", fixed=(spec,)), count=1, seed=0)
    cell.place_object(0, [0.0, 0.0, FLOOR + centre_height], quat)
    return bool(cell.execute(grasp(0.0, 0.0, FLOOR + tcp_height, a=a, width=0.07)).reward)


LYING = (math.cos(math.pi / 4), math.sin(math.pi / 4), 0.0, 0.0)  # cylinder axis along the world y axis


@pytest.mark.parametrize("above_axis, held", [(0.0, True), (0.005, True), (0.01, True), (0.018, False)])
def test_grip_on_a_lying_cylinder_follows_coulomb_friction(above_axis, held):
    """Flat pads meet a lying cylinder (radius 2 cm) with their fingertip edges when the tips stay
    above its axis; the contact normal then leans theta = asin(above_axis / r) below the horizontal
    and the grip holds while tan(theta) < mu = 1.2 (theta < 50 deg): 0, 14.5 and 30 deg hold, 64 deg
    does not.  Soft, pyramidal friction let even the 14.5 deg grasp creep out of the fingers."""
    cylinder = ObjectSpec("cylinder", "cylinder", (Part("cylinder", (0.02, 0.03)),), density=500.0)
    assert _held(cylinder, 0.02, LYING, 0.02 + above_axis) is held


def test_thin_plate_is_held_across_its_short_side():
    """A 9 mm plate on the floor, fingertips 3 mm above the floor: fingers that close fast slide over
    its top edge instead of pressing against its side (SimConfig.finger_speed)."""
    plate = ObjectSpec("plate", "flat", (Part("box", (0.033, 0.026, 0.0045)),), density=500.0)
    assert _held(plate, 0.0045, (1.0, 0.0, 0.0, 0.0), 0.003, a=math.pi / 2)


def test_tilted_grasp_executes_with_the_commanded_angle():
    cell = _box_cell()
    x, y, z = cell.object_position(0)
    command = grasp(x, y, max(z - 0.005, FLOOR + 0.01), a=0.3, b=0.3, c=-0.2)
    outcome = cell.execute(command)
    assert outcome.details["orientation_error"] < 0.02  # rad, measured from the hand's pose
    hand = np.asarray(outcome.details["T_world_hand_at_contact"])
    tilt = math.acos(hand[2, 2])
    assert abs(tilt - math.acos(command.T_world_grasp[2, 2])) < 0.02


def _box_against_wall(config):
    cell = SimCell(config, one_box(half=(0.01, 0.025, 0.02)), count=1, seed=0)
    inner_x = cell.bin.inner_size[0] / 2
    cell.place_object(0, (inner_x - 0.0105, 0.0, FLOOR + 0.02))  # 2 cm wide, touching the +x wall
    return cell


def test_short_fingers_planar_grasp_at_the_wall_hits_it_and_the_adapted_grasp_does_not():
    # Jaws along world y (a = pi/2), so the palm's 2.5 cm half depth reaches over the wall at +x.
    cell = _box_against_wall(SHORT)
    x, y, z = cell.object_position(0)
    planar = cell.execute(grasp(x, y, max(z - 0.02, FLOOR + 0.004), a=math.pi / 2, width=0.07))
    assert "wall" in planar.collisions and planar.stop_height > 0.01

    cell = _box_against_wall(SHORT)
    frame = cell.observe()
    spec = OrthoSpec.for_bin(cell.bin, 320.0)
    image = render_depth(frame.depth, frame.camera, spec)
    image = image.masked(spec.bin_interior(cell.bin), fill_height=cell.bin.wall_height)
    x_plane, y_plane = (spec.world_to_plane(cell.object_position(0)[None])[0])[:2]
    adapted = LateralController(SHORT.gripper).adapt(image, x_plane, y_plane, math.pi / 2, 3, bin=cell.bin)
    assert adapted.accepted and abs(adapted.b) > 0.1  # leans the palm away from the wall
    pose = Pose(x_plane, y_plane, adapted.z, math.pi / 2, adapted.b, adapted.c).transformed(spec.T_world_plane)
    tilted = cell.execute(GraspCommand.from_pose(pose, SHORT.gripper.width(3)))
    assert "wall" not in tilted.collisions


def test_normal_fingers_planar_grasp_at_the_wall_does_not_hit_it():
    cell = _box_against_wall(EXACT)
    x, y, z = cell.object_position(0)
    outcome = cell.execute(grasp(x, y, max(z - 0.02, FLOOR + 0.004), a=math.pi / 2, width=0.07))
    assert "wall" not in outcome.collisions


def test_user_meshes_load_and_can_be_grasped(mesh_folder):
    objects = object_set(mesh_folder)
    block = next(o for o in objects.fixed if o.name == "block")
    cell = SimCell(EXACT, ObjectSet("block", fixed=(block,)), count=1, seed=0)
    x, y, z = cell.object_position(0)
    yaw = 2 * math.atan2(*cell.data.qpos[cell._object_qpos[0] + 3 : cell._object_qpos[0] + 7][[3, 0]])
    outcome = cell.execute(grasp(x, y, max(z - 0.01, FLOOR + 0.004), a=yaw, width=0.055))  # across its 3 cm side
    assert outcome.reward == 1


def test_bad_meshes_are_refused_naming_the_file(tmp_path):
    trimesh = pytest.importorskip("trimesh")
    trimesh.creation.box((40.0, 30.0, 40.0)).export(tmp_path / "millimetres.stl")
    with pytest.raises(MeshError, match="millimetres.stl.*implausible"):
        load_mesh_object(tmp_path / "millimetres.stl")
    (tmp_path / "millimetres.json").write_text('{"unit": "mm"}')
    assert load_mesh_object(tmp_path / "millimetres.stl").radius < 0.1
    (tmp_path / "junk.obj").write_text("this is not a mesh")
    with pytest.raises(MeshError, match="junk.obj"):
        load_mesh_object(tmp_path / "junk.obj")


def _l_shape(trimesh):
    """An L of two boxes (6 x 2 x 2 cm and 2 x 4 x 2 cm), not convex, as one mesh."""
    long = trimesh.creation.box((0.06, 0.02, 0.02))
    foot = trimesh.creation.box((0.02, 0.04, 0.02))
    foot.apply_translation((0.02, 0.03, 0.0))
    return long, foot


def test_convex_decompositions_open_scans_and_urdf_folders_load(tmp_path):
    trimesh = pytest.importorskip("trimesh")
    long, foot = _l_shape(trimesh)
    # A decomposition written as OBJ groups (as V-HACD and CoACD write them): each group one part.
    scene = trimesh.Scene({"hull_0": long, "hull_1": foot})
    (tmp_path / "parts.obj").write_text(trimesh.exchange.obj.export_obj(scene, include_normals=False))
    parts = load_mesh_object(tmp_path / "parts.obj")
    assert len(parts.parts) == 2
    vertices = np.concatenate([np.asarray(p.vertices) for p in parts.parts])
    np.testing.assert_allclose(np.ptp(vertices, axis=0), (0.06, 0.06, 0.02), atol=1e-6)
    # An open box (a scan with a hole) is convex: its hull, silently.
    open_box = trimesh.creation.box((0.04, 0.04, 0.04))
    open_box.update_faces(np.arange(len(open_box.faces)) != 0)
    open_box.export(tmp_path / "holey.stl")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert len(load_mesh_object(tmp_path / "holey.stl").parts) == 1
    # An open ring (a tape roll scanned with a hole) is not: its hull, with a warning that says so.
    ring = trimesh.creation.annulus(r_min=0.02, r_max=0.03, height=0.02)
    ring.update_faces(np.arange(len(ring.faces)) >= 12)  # a hole of 12 faces
    assert not ring.is_watertight and len(ring.split(only_watertight=False)) == 1
    ring.export(tmp_path / "open_ring.stl")
    with pytest.warns(UserWarning, match="open_ring.stl.*convex hull"):
        assert len(load_mesh_object(tmp_path / "open_ring.stl").parts) == 1
    # A public object set's layout: one folder per object with a URDF (scale, mass, friction).
    folder = tmp_path / "set" / "lshape"
    folder.mkdir(parents=True)
    in_centimetres = trimesh.Scene({"a": long.copy().apply_scale(100), "b": foot.copy().apply_scale(100)})
    (folder / "collision.obj").write_text(trimesh.exchange.obj.export_obj(in_centimetres))
    (folder / "model.urdf").write_text(
        '<robot name="l"><link name="base"><contact><lateral_friction value="0.6"/></contact>'
        '<inertial><mass value="0.08"/></inertial><collision><geometry>'
        '<mesh filename="collision.obj" scale="0.01 0.01 0.01"/></geometry></collision></link></robot>'
    )
    (loaded,) = object_set(tmp_path / "set").fixed
    assert loaded.name == "lshape" and loaded.friction == 0.6 and len(loaded.parts) == 2
    volume = 0.06 * 0.02 * 0.02 + 0.02 * 0.04 * 0.02
    assert loaded.density == pytest.approx(0.08 / volume, rel=1e-3)
    cell = SimCell(EXACT, ObjectSet("l", fixed=(loaded,)), count=1, seed=0)  # MuJoCo builds it
    assert cell.remaining() == 1


@pytest.mark.slow  # two full episodes
def test_same_seed_and_actions_give_the_same_outcomes():
    outcomes = []
    for _ in range(2):
        cell = SimCell(SimConfig(), "train", count=8, seed=9)
        rng = np.random.default_rng(4)
        run = []
        for _ in range(3):
            frame = cell.observe()
            x, y = rng.uniform(-0.1, 0.1), rng.uniform(-0.06, 0.06)
            outcome = cell.execute(grasp(x, y, FLOOR + 0.01, a=rng.uniform(-1.5, 1.5), width=0.055))
            run.append(
                (outcome.reward, round(outcome.final_width, 9), outcome.collisions, float(np.nansum(frame.depth)))
            )
        outcomes.append(run)
    assert outcomes[0] == outcomes[1]


def test_restored_snapshot_repeats_observation_and_outcome_of_a_grasp():
    cell = _box_cell(SimConfig())  # with camera noise: its generator is restored too
    x, y, z = cell.object_position(0)
    command = grasp(x, y, max(z - 0.01, FLOOR + 0.004), width=0.07)
    snapshot = cell.snapshot()
    runs = []
    for _ in range(2):
        frame = cell.observe()
        outcome = cell.execute(command)
        runs.append(
            (
                float(np.nansum(frame.depth)),
                outcome.reward,
                round(outcome.final_width, 9),
                cell.remaining(),
                tuple(np.round(cell.object_position(0), 9)),
            )
        )
        cell.restore(snapshot)
    assert runs[0] == runs[1]
    assert runs[0][1] == 1 and runs[0][3] == 0  # a successful grasp: the restore brought the box back
    assert cell.remaining() == 1
    other = SimCell(SimConfig(), "train", count=3, seed=1)
    with pytest.raises(ValueError, match="another scene"):
        other.restore(snapshot)


def test_unstable_physics_is_detected_and_reset():
    cell = SimCell(EXACT, "train", count=3, seed=4)
    cell.data.qvel[cell._object_dof[0]] = np.nan
    outcome = cell.execute(grasp(0.0, 0.0, FLOOR + 0.01))
    assert outcome.unstable and outcome.reward == 0 and outcome.details["problem"] == "non-finite state"
    assert np.isfinite(cell.data.qpos).all() and cell.remaining() == 3  # rebuilt from its seed


def _oracle_policy(cell):
    """Grasp the highest remaining object from above, jaws along its yaw (needs the simulator's state)."""

    def policy(frame, history):
        inside = [i for i, flag in enumerate(cell.state.in_pick_bin) if flag]
        if not inside:
            return None
        i = max(inside, key=lambda k: cell.object_position(k)[2])
        x, y, z = cell.object_position(i)
        return grasp(x, y, max(z - 0.01, FLOOR + 0.004), a=0.3 * len(history), width=0.07)

    return policy


def test_n_out_of_m_episode_counts_attempts_without_replacement():
    from binpick.eval.episode import default_attempt_cap, run_episode

    cell = SimCell(EXACT, "train", count=5, seed=0)
    result = run_episode(cell, _oracle_policy(cell), n=2, m=5, seed=21)
    assert result.objects == 5 and result.attempts == len([r for r in result.rows if not r["unstable"]])
    assert result.successes == sum(r["reward"] for r in result.rows)
    assert cell.remaining() == 5 - result.successes - result.lost
    assert result.stopped_because in ("target reached", "attempt cap")
    assert result.attempts <= default_attempt_cap(2)
    if result.stopped_because == "target reached":
        assert result.successes == 2
    again = run_episode(cell, _oracle_policy(cell), n=2, m=5, seed=21)
    assert again.rows == [dict(r, duration_s=a["duration_s"]) for r, a in zip(result.rows, again.rows)]


def test_episode_stops_at_the_cap_for_a_policy_that_always_misses():
    from binpick.eval.episode import run_episode

    cell = SimCell(EXACT, "train", count=3, seed=0)
    empty_corner = lambda frame, history: grasp(0.12, 0.07, FLOOR + 0.004, width=0.025)  # noqa: E731
    result = run_episode(cell, empty_corner, n=1, m=3, seed=5, max_attempts=4)
    assert result.attempts == 4 and result.successes == 0 and result.stopped_because == "attempt cap"
    with pytest.raises(ValueError, match="0 < n <= m"):
        run_episode(cell, empty_corner, n=4, m=3, seed=5)


def test_episode_ends_when_the_last_object_has_left_the_bin():
    """An object thrown out of the pick bin counts as lost; with none left, grasping at the bare floor
    until the cap would only add failures, so the episode ends ("bin empty")."""
    from binpick.eval.episode import run_episode

    cell = SimCell(EXACT, "train", count=1, seed=0)

    def push_it_off(frame, history):
        if not history:  # as if the first attempt had flung it into the filing bin
            filing_bin = EXACT.T_world_bin[:3, 3] + np.array([*EXACT.filing_offset, 0.05])
            cell.place_object(0, filing_bin, settle=False)
        return grasp(0.12, 0.07, FLOOR + 0.004, width=0.025)

    result = run_episode(cell, push_it_off, n=1, m=1, seed=5)
    assert (result.attempts, result.successes, result.lost, result.stopped_because) == (1, 0, 1, "bin empty")


def test_an_object_taken_out_of_the_bin_is_gone_from_the_next_frame():
    """Objects leave the pick bin by a jump of their pose (to be parked above the filing bin); the
    next frame must not show them where they were (a stale render once showed a lost object to the
    planner for one more attempt)."""
    cell = SimCell(EXACT, "train", count=1, seed=0)
    cell.reset(5, 1)

    def highest_over_the_bin(frame):
        points, _ = frame.camera.depth_to_points(frame.depth)
        return points[cell.bin.contains(points, margin=0.01), 2].max() - FLOOR  # (not the walls)

    assert highest_over_the_bin(cell.observe()) > 0.01
    cell._to_filing_bin(0)
    assert highest_over_the_bin(cell.observe()) < 0.003


def test_clutter_protocol_ends_a_round_after_consecutive_failures():
    from binpick.eval.episode import run_episode

    cell = SimCell(EXACT, "train", count=3, seed=0)
    empty_corner = lambda frame, history: grasp(0.12, 0.07, FLOOR + 0.004, width=0.025)  # noqa: E731
    result = run_episode(cell, empty_corner, n=3, m=3, seed=5, max_consecutive_failures=2)
    assert result.attempts == 2 and result.stopped_because == "2 failures in a row"
    assert result.declutter_rate == 0.0


def test_wall_less_table_is_built_and_its_image_is_not_cut_off():
    import dataclasses

    from binpick.model.heuristic import HeightHeuristic
    from binpick.planner import Planner
    from binpick.workspace import Bin

    config = dataclasses.replace(EXACT, bin=Bin(wall_height=0.0))
    cell = SimCell(config, one_box(), count=1, seed=0)
    assert cell.remaining() == 1
    planner = Planner(HeightHeuristic(config.gripper.primitive_widths), config.gripper, cell.bin)
    image = planner.orthographic(cell.observe())
    outside = ~planner.interior
    # Outside the table's footprint the image shows what the camera sees (the plate's rim, the
    # ground), not unknown cells that would look like a cliff.
    assert np.isfinite(image.height[outside]).mean() > 0.9


def _two_slabs(config):
    """Two 1.5 cm thin slabs standing side by side, 1.6 cm apart along x: a 7 cm grasp closes on both."""
    slab = ObjectSpec("slab", "box", (Part("box", (0.0075, 0.02, 0.02)),), density=300.0)
    cell = SimCell(config, ObjectSet("slabs", fixed=(slab,)), count=2, seed=0)
    cell.place_object(0, (-0.008, 0.0, FLOOR + 0.02), settle=False)
    cell.place_object(1, (0.008, 0.0, FLOOR + 0.02))
    return cell


@pytest.mark.parametrize("counts_as", [False, True], ids=["failure", "success"])
def test_a_grasp_that_carries_two_objects_is_a_double_pick(counts_as):
    from dataclasses import replace

    cell = _two_slabs(replace(EXACT, double_pick_success=counts_as))
    outcome = cell.execute(grasp(0.0, 0.0, FLOOR + 0.012, a=0.0, width=0.07))  # jaws along x: across both
    assert outcome.objects_lifted == 2 and outcome.double_pick and len(outcome.details["carried"]) == 2
    assert outcome.reward == int(counts_as)  # a failure unless the cell is told to count it
    assert cell.remaining() == 0  # both went to the filing bin
    single = _two_slabs(EXACT)
    one = single.execute(grasp(-0.008, 0.0, FLOOR + 0.012, a=math.pi / 2, width=0.055))  # along the slab
    assert (one.reward, one.objects_lifted, one.double_pick, single.remaining()) == (1, 1, False, 1)


def test_a_scene_drops_only_what_fits_its_bin():
    from binpick.sim.dropping import fitting
    from binpick.workspace import Bin

    brick = ObjectSpec("brick", "box", (Part("box", (0.05, 0.04, 0.03)),))  # 10 x 8 x 6 cm: 0.48 l
    rod = ObjectSpec("rod", "box", (Part("box", (0.2, 0.01, 0.01)),))  # 40 cm: longer than the floor's diagonal
    bin = Bin((0.28, 0.18), 0.08)  # 4.03 l up to the wall top
    np.testing.assert_allclose(brick.extents, (0.1, 0.08, 0.06))
    assert len(fitting([brick] * 12, bin)) == 8 and fitting([rod, brick], bin) == [brick]
    assert len(fitting([brick] * 12, Bin((0.28, 0.18), 0.0))) == 10  # a table: filled up to 10 cm
    cell = SimCell(EXACT, ObjectSet("bricks", fixed=(brick,)), count=12, seed=0)
    assert cell.state.not_dropped == 4 and cell.remaining() + cell.state.lost_dropping == 8


def test_an_episode_whose_physics_stays_unstable_ends_instead_of_rebuilding_forever():
    from binpick.cell import GraspOutcome
    from binpick.eval.episode import UNSTABLE_IN_A_ROW, run_episode

    class Unstable:
        """A cell whose every attempt goes unstable (as interlocked scanned objects did)."""

        executed = 0

        def reset(self, seed=None, count=None):
            return count

        def observe(self):
            return None

        def execute(self, command):
            self.executed += 1
            return GraspOutcome(reward=0, final_width=0.0, unstable=True)

    cell = Unstable()
    result = run_episode(cell, lambda frame, history: grasp(0.0, 0.0, 0.01), 5, 20, 0)
    assert result.stopped_because.startswith("physics unstable") and cell.executed == UNSTABLE_IN_A_ROW
    assert result.attempts == 0 and result.unstable == UNSTABLE_IN_A_ROW


def test_objects_that_settle_into_each_other_are_taken_out_and_counted():
    cell = SimCell(EXACT, one_box(), count=2, seed=0)
    cell.place_object(0, (0.0, 0.0, FLOOR + 0.02), settle=False)
    cell.place_object(1, (0.0, 0.0, FLOOR + 0.02), settle=False)  # the same place: 4 cm deep in each other
    import mujoco

    mujoco.mj_forward(cell.model, cell.data)
    assert cell._deepest_object_pair() == (0, 1)
    cell._part_interlocked()
    assert cell.state.not_dropped == 1 and cell.remaining() == 1 and cell._unstable() is None


def test_an_object_longer_than_the_bin_is_wide_is_dropped_lying_flat_along_the_bin():
    rod = ObjectSpec("rod", "box", (Part("box", (0.12, 0.01, 0.005)),))  # 24 cm: longer than the 18 cm side
    cell = SimCell(EXACT, ObjectSet("rod", fixed=(rod,)), count=1, seed=0)
    assert cell.remaining() == 1 and cell.object_position(0)[2] - FLOOR < 0.008  # on the floor, not on the walls
