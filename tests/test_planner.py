"""The planner facade end to end on synthetic frames, with the model-free baseline and a tiny network."""

import dataclasses
import json
from dataclasses import replace

import numpy as np
import pytest

from binpick.camera import Camera, D435_640x480, look_at
from binpick.frame import RGBDFrame
from binpick.geometry import invert_transform
from binpick.gripper import Gripper
from binpick.model.heuristic import HeightHeuristic
from binpick.planner import Planner, PlannerConfig, raised_cells
from binpick.synthetic import Box, SyntheticScene
from binpick.workspace import Bin

GRIPPER = Gripper()


def frame_of(scene, eye=(0.0, -0.05, 0.45)):
    return scene.render(Camera(D435_640x480, look_at(eye, (0.0, 0.0, 0.0))))


@pytest.fixture(scope="module")
def cluttered():
    return SyntheticScene.random(np.random.default_rng(4), 12)


def test_plan_returns_ranked_grasps_inside_the_bin_with_consistent_frames(cluttered):
    frame = frame_of(cluttered)
    planner = Planner(HeightHeuristic(GRIPPER.primitive_widths), GRIPPER, cluttered.bin)
    result = planner.plan(frame)
    assert 1 <= len(result.grasps) <= 5
    assert [g.rank for g in result.grasps] == list(range(len(result.grasps)))
    assert all(a.reward >= b.reward for a, b in zip(result.grasps, result.grasps[1:]))
    for grasp in result.grasps:
        assert cluttered.bin.contains(grasp.T_world_grasp[:3, 3][None])[0]
        np.testing.assert_allclose(
            grasp.T_world_grasp, planner.spec.T_world_plane @ grasp.pose_plane.to_matrix(), atol=1e-12
        )
        np.testing.assert_allclose(
            grasp.T_cam_grasp, invert_transform(frame.camera.T_world_cam) @ grasp.T_world_grasp, atol=1e-9
        )
        np.testing.assert_allclose(grasp.pose_world.to_matrix(), grasp.T_world_grasp, atol=1e-9)
        assert abs(grasp.pose_plane.b) <= 0.5 + 1e-9 and abs(grasp.pose_plane.c) <= 0.5 + 1e-9
    assert set(result.timing_ms) == {"processing", "inference", "adaption", "overall"}
    assert result.rewards.shape[:2] == (20, 4)
    json.dumps(result.to_dict())  # the CLI's contract: plain JSON


def test_grasps_near_points_to_avoid_are_skipped(cluttered):
    frame = frame_of(cluttered)
    planner = Planner(HeightHeuristic(GRIPPER.primitive_widths), GRIPPER, cluttered.bin)
    first = planner.plan(frame).grasps
    failed = [g.T_world_grasp[:3, 3] for g in first[:2]]
    again = planner.plan(frame, avoid=failed)
    assert again.grasps and again.rejections["near_a_failed_grasp"] > 0
    radius = planner.config.avoid_radius
    for grasp in again.grasps:  # measured in the image plane, which is level here
        assert all(np.hypot(*(grasp.T_world_grasp[:2, 3] - point[:2])) > radius - 1e-9 for point in failed)
    assert again.grasps[0].reward <= first[0].reward


def test_the_episode_policy_avoids_the_failures_since_the_last_success(cluttered):
    from binpick.cell import GraspCommand, GraspOutcome
    from binpick.planner.policy import PlannerPolicy

    frame = frame_of(cluttered)
    planner = Planner(HeightHeuristic(GRIPPER.primitive_widths), GRIPPER, cluttered.bin)
    policy = PlannerPolicy(planner, np.random.default_rng(0), "greedy", remember=5)
    outcome = lambda reward: GraspOutcome(reward=reward, final_width=0.0)  # noqa: E731
    first = policy(frame, [])
    history = [(first, outcome(0))]
    second = policy(frame, history)
    assert np.hypot(*(second.T_world_grasp[:2, 3] - first.T_world_grasp[:2, 3])) > planner.config.avoid_radius
    history.append((second, outcome(0)))
    third = policy(frame, history)
    for earlier in (first, second):
        assert np.hypot(*(third.T_world_grasp[:2, 3] - earlier.T_world_grasp[:2, 3])) > planner.config.avoid_radius
    # after a success, the old failures no longer count: the best grasp is allowed again
    history.append((third, outcome(1)))
    assert np.allclose(
        policy(frame, history).T_world_grasp, PlannerPolicy(planner, np.random.default_rng(0))(frame, []).T_world_grasp
    )
    assert isinstance(first, GraspCommand)


def test_a_box_alone_is_grasped_with_the_jaws_beside_it_not_on_it():
    centre, half, yaw = np.array([0.02, -0.01]), np.array([0.04, 0.012]), 0.4
    scene = SyntheticScene(Bin(), (Box((*centre, 0.025), (*half, 0.025), yaw=yaw),))
    result = Planner(HeightHeuristic(GRIPPER.primitive_widths), GRIPPER, scene.bin).plan(frame_of(scene))
    rotation = np.array([[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]])
    for grasp in result.grasps:
        pose = grasp.pose_plane
        jaw = pose.rotation[:2, 0]
        local_centre = rotation.T @ (np.array([pose.x, pose.y]) - centre)
        assert (np.abs(local_centre) <= half).all()  # the grasp point is on the box
        for side in (-1, 1):  # both jaws come down beside it
            local_jaw = rotation.T @ (np.array([pose.x, pose.y]) + side * 0.5 * grasp.width * jaw - centre)
            assert (np.abs(local_jaw) > half - 1e-3).any()


@pytest.mark.slow  # a learning run or many plans with the real model: tens of seconds
def test_a_box_too_wide_for_the_jaws_gives_no_grasp_unless_fallbacks_are_asked_for():
    # A slab filling the bin's floor but for 5 mm along each wall: a finger lands on it wherever the
    # jaws straddle a point on it (the gap by the walls is too narrow for a finger).
    scene = SyntheticScene(Bin(), (Box((0.0, 0.0, 0.02), (0.135, 0.085, 0.02)),))
    model = HeightHeuristic(GRIPPER.primitive_widths)
    honest = Planner(model, GRIPPER, scene.bin, PlannerConfig(max_candidates=300)).plan(frame_of(scene))
    assert honest.grasps == [] and honest.rejections["too_shallow"] > 0
    result = Planner(model, GRIPPER, scene.bin, PlannerConfig(fallback=True)).plan(frame_of(scene))
    assert result.grasps and all(g.relaxed == "too_shallow" for g in result.grasps)
    assert result.rejections["too_shallow"] >= len(result.grasps)
    assert [g.rank for g in result.grasps] == list(range(len(result.grasps)))
    assert json.loads(json.dumps(result.to_dict()))["grasps"][0]["relaxed"] == "too_shallow"
    # With the depth check off the jaws close over the slab's top: they hold nothing (the held check).
    lateral = Planner(model, GRIPPER, scene.bin).config.lateral
    off = Planner(model, GRIPPER, scene.bin, PlannerConfig(lateral=replace(lateral, min_grasp_depth=0.0)))
    result = off.plan(frame_of(scene))
    assert result.grasps == [] and result.rejections["nothing_held"] > 0 and "too_shallow" not in result.rejections
    # With both off the same frame gives grasps that passed every check.
    both = replace(lateral, min_grasp_depth=0.0, min_held_height=0.0)
    result = Planner(model, GRIPPER, scene.bin, PlannerConfig(lateral=both)).plan(frame_of(scene))
    assert result.grasps and all(g.relaxed is None for g in result.grasps) and "too_shallow" not in result.rejections


@pytest.mark.slow  # a dozen plans with the shipped model: the slow tier
def test_a_shallow_second_pass_grasps_bars_that_a_10_mm_depth_refuses_and_leaves_other_plans_alone(cluttered):
    # A slab 2 cm high over the whole floor with bars 9 mm above it: a finger lands on the slab
    # (or a bar), so no grasp has 10 mm of depth, but across a bar it has 9.
    bars = tuple(Box((x, 0.0, 0.0245), (0.005, 0.07, 0.0045)) for x in (-0.09, 0.0, 0.09))
    scene = SyntheticScene(Bin(), (Box((0.0, 0.0, 0.01), (0.138, 0.088, 0.01)), *bars))
    model = HeightHeuristic(GRIPPER.primitive_widths)
    honest = Planner(model, GRIPPER, scene.bin, PlannerConfig(shallow_depth=0.0)).plan(frame_of(scene))
    assert honest.grasps == [] and honest.rejections["too_shallow"] > 0
    second = Planner(model, GRIPPER, scene.bin).plan(frame_of(scene))  # the default: a second pass at 5 mm
    assert second.grasps and all(g.relaxed == "too_shallow" for g in second.grasps)
    assert all(abs(abs(g.pose_plane.x) - 0.09) < 0.01 or abs(g.pose_plane.x) < 0.01 for g in second.grasps)  # on a bar
    plain = Planner(model, GRIPPER, cluttered.bin, PlannerConfig(shallow_depth=0.0)).plan(frame_of(cluttered))
    again = Planner(model, GRIPPER, cluttered.bin).plan(frame_of(cluttered))
    assert plain.grasps and [g.to_dict() for g in again.grasps] == [g.to_dict() for g in plain.grasps]


def test_planar_mode_keeps_b_and_c_zero(cluttered):
    result = Planner(
        HeightHeuristic(GRIPPER.primitive_widths), GRIPPER, cluttered.bin, PlannerConfig(mode="planar")
    ).plan(frame_of(cluttered))
    assert result.grasps and all(g.pose_plane.b == 0 and g.pose_plane.c == 0 for g in result.grasps)


def test_a_frame_with_nothing_to_grasp_gives_an_empty_list_and_reasons():
    camera = Camera(D435_640x480, look_at((0.0, 0.0, 0.45), (0.0, 0.0, 0.0)))
    depth = np.full((480, 640), np.nan, dtype=np.float32)
    depth[:5] = 0.45  # a few valid pixels, none over the bin
    frame = RGBDFrame(depth, camera)
    result = Planner(HeightHeuristic(GRIPPER.primitive_widths), GRIPPER, Bin()).plan(frame)
    assert result.grasps == [] and result.rejections == {"no_candidate_over_the_bin": 1}
    anywhere = Planner(HeightHeuristic(GRIPPER.primitive_widths), GRIPPER, Bin(), PlannerConfig(min_centre_height=None))
    result = anywhere.plan(frame)
    assert result.grasps == [] and result.rejections.get("too_little_depth", 0) > 0


def test_raised_cells_drop_noise_specks_but_keep_blobs_edges_and_thin_ridges():
    height = np.zeros((12, 12))
    height[1, 1] = 0.006  # a lone cell
    height[1, 5:7] = 0.006  # a pair
    height[4:7, 1:4] = 0.006  # a 3 x 3 blob: its corners have two raised neighbours
    height[9, 2:9] = 0.006  # a one-cell-wide ridge
    height[5, 8] = np.nan  # unknown
    raised = raised_cells(height, 0.004)
    assert not raised[1, 1] and not raised[1, 5:7].any()
    assert raised[4:7, 1:4].all()
    assert raised[9, 3:8].all() and not raised[9, 2] and not raised[9, 8]  # the ridge's ends have one neighbour
    assert raised.sum() == 9 + 5


def test_depth_noise_on_an_empty_bin_gives_no_grasp_but_a_small_object_does():
    camera = Camera(D435_640x480, look_at((0.0, 0.0, 0.45), (0.0, 0.0, 0.0)))
    empty = SyntheticScene(Bin(), ()).render(camera)
    planner = Planner(HeightHeuristic(GRIPPER.primitive_widths), GRIPPER, Bin())
    result = planner.plan(empty)
    assert result.grasps == [] and result.rejections == {"bin_looks_empty": 1}

    def raised_by(rows, cols, dz=0.006):
        depth = empty.depth.copy()
        depth[rows, cols] -= dz  # nearer the camera: higher above the floor
        return RGBDFrame(depth, camera, empty.color)

    speck = raised_by(slice(236, 237), slice(316, 317))  # one pixel: one orthographic cell raised
    assert planner.plan(speck).rejections == {"bin_looks_empty": 1}
    patch = raised_by(slice(226, 254), slice(306, 334), dz=0.012)  # 28 x 28 pixels: about 2 cm
    grasps = planner.plan(patch).grasps
    assert grasps and abs(grasps[0].pose_world.x) < 0.014 and abs(grasps[0].pose_world.y) < 0.014  # on the patch
    thin = planner.plan(raised_by(slice(226, 254), slice(306, 334)))  # 6 mm: as high as real depth noise
    assert thin.grasps == [] and thin.rejections.get("nothing_held")


def test_planner_runs_a_tiny_network_and_refuses_a_mismatched_one(cluttered):
    torch = pytest.importorskip("torch")
    from binpick.model.backend import RewardModel, TorchBackend
    from binpick.model.checkpoint import CheckpointMismatch, ModelCard
    from binpick.model.network import GraspNetwork, LayerSpec, architecture

    config = architecture(
        "fast", layers=(LayerSpec(4, 4, 1, 2), LayerSpec(4, 5), LayerSpec(4, 3, 2), LayerSpec(4, 3, 2), LayerSpec(4, 3))
    )
    torch.manual_seed(0)
    model = RewardModel(TorchBackend(GraspNetwork(config), "cpu"), ModelCard(config, rotations=6))
    result = Planner(model, GRIPPER, cluttered.bin).plan(frame_of(cluttered))
    assert result.rewards.shape[:2] == (6, 4) and result.grasps
    other = RewardModel(model.backend, ModelCard(config, rotations=6, primitive_widths=(0.02, 0.03, 0.05, 0.08)))
    with pytest.raises(CheckpointMismatch, match="narrower than every opening"):
        Planner(other, dataclasses.replace(GRIPPER, max_stroke=0.015, primitive_widths=(0.015,)), cluttered.bin)
    with pytest.raises(ValueError, match="colour"):
        Planner(model, GRIPPER, cluttered.bin).plan(RGBDFrame(frame_of(cluttered).depth, frame_of(cluttered).camera))


def test_a_gripper_plans_with_the_model_openings_its_stroke_allows(cluttered):
    torch = pytest.importorskip("torch")
    from binpick.gripper import ANY_GRIPPER_WIDTHS
    from binpick.model.backend import RewardModel, TorchBackend
    from binpick.model.checkpoint import ModelCard
    from binpick.model.network import GraspNetwork, LayerSpec, architecture

    config = architecture(
        "fast",
        layers=(LayerSpec(4, 4, 1, 2), LayerSpec(4, 5), LayerSpec(4, 3, 2), LayerSpec(4, 3, 2), LayerSpec(4, 3)),
        primitives=len(ANY_GRIPPER_WIDTHS),
    )
    torch.manual_seed(0)
    card = ModelCard(config, rotations=6, primitive_widths=ANY_GRIPPER_WIDTHS)
    model = RewardModel(TorchBackend(GraspNetwork(config), "cpu"), card)
    full = model.rewards(np.zeros((1, 4, 40, 40), dtype=np.float32))
    for stroke, usable in ((0.06, 3), (0.12, 6)):  # of 2 / 3.5 / 5 / 6.5 / 8 / 10 cm
        gripper = dataclasses.replace(GRIPPER, max_stroke=stroke, primitive_widths=None, palm_half_length=0.08)
        planner = Planner(model, gripper, cluttered.bin, PlannerConfig(rate_candidates_only=False, max_candidates=300))
        result = planner.plan(frame_of(cluttered))
        assert planner.gripper.primitive_widths == ANY_GRIPPER_WIDTHS[:usable]
        assert result.rewards.shape[1] == usable
        assert result.grasps and all(
            g.width <= stroke and g.width == ANY_GRIPPER_WIDTHS[g.primitive] for g in result.grasps
        )
        # The channels kept are the model's own for those openings (a prefix: widths are sorted).
        crop = planner.model.rewards(np.zeros((1, 4, 40, 40), dtype=np.float32))
        np.testing.assert_array_equal(crop[:, :usable], full[:, :usable])


def test_planner_warns_when_planning_with_other_controller_settings_than_trained():
    import dataclasses
    import warnings

    from binpick import config
    from binpick.lateral import LateralConfig
    from binpick.model.checkpoint import ModelCard
    from binpick.model.network import architecture

    class Model:  # the planner reads only the card here
        def __init__(self, provenance):
            self.card = ModelCard(architecture("fast"), rotations=6, provenance=provenance)

    trained = json.loads(json.dumps(config.to_dict(LateralConfig())))
    deeper = PlannerConfig(lateral=dataclasses.replace(LateralConfig(), grasp_depth=0.03))
    with pytest.warns(UserWarning, match=r"grasp_depth 0.02 \(trained\) vs 0.03 \(now\)"):
        Planner(Model({"controller": trained}), GRIPPER, Bin(), deeper)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        Planner(Model({"controller": trained}), GRIPPER, Bin())  # the same settings
        Planner(Model({}), GRIPPER, Bin(), deeper)  # a card that does not say: not checked
    # Without settings of its own the planner takes the card's (a model trained with a deeper grasp).
    trained_deeper = {**trained, "grasp_depth": 0.03}
    assert Planner(Model({"controller": trained_deeper}), GRIPPER, Bin()).config.lateral.grasp_depth == 0.03
    assert Planner(Model({}), GRIPPER, Bin()).config.lateral == LateralConfig()
    # A card's planning_controller changes the trained settings it plans with by default; settings
    # given explicitly still win.
    planning = {"controller": trained_deeper, "planning_controller": {"slope_statistic": "median", "certainty": 0.0}}
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        chosen = Planner(Model(planning), GRIPPER, Bin()).config.lateral
    assert (chosen.slope_statistic, chosen.certainty, chosen.grasp_depth) == ("median", 0.0, 0.03)
    with pytest.warns(UserWarning, match="grasp_depth"):  # it was trained deeper than the defaults
        explicit = Planner(Model(planning), GRIPPER, Bin(), PlannerConfig(lateral=LateralConfig()))
    assert explicit.config.lateral == LateralConfig()
    with pytest.raises(Exception, match="planning_controller"):
        Planner(Model({"controller": trained, "planning_controller": {"no_such_field": 1}}), GRIPPER, Bin())


def test_shipped_6dof_model_plans_with_the_median_slope_controller_it_was_trained_with():
    from binpick.model.checkpoint import read_card
    from binpick.planner import card_controller
    from binpick.pretrained import DEFAULT_FOR_KIND, model_folder

    card = read_card(model_folder(DEFAULT_FOR_KIND["6dof"]))
    assert card_controller(card).slope_statistic == "median" and card_controller(card).certainty == 0.0
    assert card.provenance["controller"]["slope_statistic"] == "median"  # trained with it, not changed afterwards


def test_with_a_tilted_camera_the_network_sees_heights_above_the_floor():
    """The planning bin of a tilted camera has a floor tilted against the image plane: by default the
    network is shown a level floor (what it was trained on), with ``above_plane`` the ramp."""
    # (a floor wider than the image, so that every known cell but the box's is floor)
    scene = SyntheticScene(Bin(wall_height=0.0, wall_thickness=0.05), [Box((0.0, 0.0, 0.015), (0.03, 0.02, 0.015))])
    eye = (0.0, -0.19, 0.41)  # 0.43 rad off the vertical, looking at the bin centre
    frame = scene.render(Camera(D435_640x480, look_at(eye, (0.0, 0.0, 0.0))))
    planning_bin = scene.bin.facing_camera(frame.camera.T_world_cam)
    assert abs(planning_bin.floor_plane[2]) > 0.3  # the floor rises by > 0.3 m per metre in the image

    class Recording(HeightHeuristic):
        def rewards(self, batch):
            self.batch = batch
            return super().rewards(batch)

    spread = {}
    for heights in ("above_floor", "above_plane"):
        model = Recording(GRIPPER.primitive_widths)
        config = PlannerConfig(network_heights=heights, rate_candidates_only=False)  # whole rotated images
        planner = Planner(model, GRIPPER, planning_bin, config)
        result = planner.plan(frame)
        assert result.grasps and abs(result.grasps[0].pose_plane.b) + abs(result.grasps[0].pose_plane.c) > 0.3
        channel = model.batch[0, 0]  # rotation 0, height channel: (h + offset) / scale, 0 where unknown
        known = channel[channel > 0]  # mostly floor: the box covers < 5 % (and the rotation blends the border)
        spread[heights] = np.median(np.abs(known - np.median(known)))  # robust spread of the floor
    inputs = model.card.inputs
    assert spread["above_floor"] < 0.002 / inputs.height_scale  # level to 2 mm
    assert spread["above_plane"] > 0.02 / inputs.height_scale  # a ramp of several cm
    with pytest.raises(ValueError, match="network_heights"):
        PlannerConfig(network_heights="above_table")


def test_refinement_rerates_the_top_candidates_between_grid_cells_and_reranks_them(cluttered):
    """``refine``: the first candidates move to the best of 27 poses around their output cell; the
    unshifted pose is among them, so no refined estimate is below its cell's; the estimate is the
    network's reward of the window at the refined pose; the refined ones come first, best first."""
    pytest.importorskip("onnxruntime")
    from binpick.model.backend import load_model
    from binpick.model.inputs import network_input
    from binpick.pretrained import DEFAULT_FOR_KIND, model_folder
    from binpick.window import crop_window

    model = load_model(model_folder(DEFAULT_FOR_KIND["6dof"]), "onnx")  # one network: the 32-bit split
    frame = frame_of(cluttered)
    plain = Planner(model, GRIPPER, cluttered.bin, PlannerConfig(grasps=1))
    refined = Planner(model, GRIPPER, cluttered.bin, PlannerConfig(grasps=3, refine=6, nms_radius=0.0))
    before, after = plain.plan(frame), refined.plan(frame)
    np.testing.assert_allclose(after.rewards, before.rewards)  # the grid itself is unchanged
    assert after.grasps and all(a.reward >= b.reward for a, b in zip(after.grasps, after.grasps[1:]))
    card = model.card
    channels = network_input(after.image.height, after.image.color, card.inputs)
    stride_m = plain.grid.stride / plain.grid.pixels_per_metre
    for grasp in after.grasps:
        k, m, i, j = grasp.index
        cell_x, cell_y, cell_a = plain.grid.pose(k, i, j)
        pose = grasp.pose_plane
        assert grasp.reward >= after.rewards[k, m, i, j] - 1e-4  # the cell's own pose was a choice
        assert abs(pose.x - cell_x) <= stride_m and abs(pose.y - cell_y) <= stride_m and abs(pose.a - cell_a) < 0.14
        window = crop_window(channels, plain.spec, pose.x, pose.y, pose.a, card.window_size, fill=0.0)
        again = model.rewards(np.moveaxis(window, -1, 0)[None].astype(np.float32))[0, m, 0, 0]
        assert again == pytest.approx(grasp.reward, abs=1e-4)
    # Without refinement, the cell's window gives the grid's reward: the crops match the rotated images.
    top = before.grasps[0]
    k, m, i, j = top.index
    window = crop_window(
        channels, plain.spec, top.pose_plane.x, top.pose_plane.y, top.pose_plane.a, card.window_size, fill=0.0
    )
    assert model.rewards(np.moveaxis(window, -1, 0)[None].astype(np.float32))[0, m, 0, 0] == pytest.approx(
        top.reward, abs=2e-3
    )
    with pytest.raises(ValueError, match="refine"):
        PlannerConfig(refine=-1)


def test_smoothing_passes_over_an_isolated_spike_of_the_reward_map(cluttered):
    """``smoothing``: candidates are ordered by the blurred map, so one cell rated 1 among neighbours
    rated 0 loses to a grasp whose neighbourhood is rated well; grasps keep their own cell's reward."""
    frame = frame_of(cluttered)
    plain = Planner(HeightHeuristic(GRIPPER.primitive_widths), GRIPPER, cluttered.bin, PlannerConfig(grasps=1))
    k, m, i, j = plain.plan(frame).grasps[0].index

    class Spiked(HeightHeuristic):
        def rewards(self, batch):
            rewards = super().rewards(batch).copy()
            rewards[k, :, i - 2 : i + 3, j - 2 : j + 3] = 0.0
            rewards[k, m, i, j] = 1.0
            return rewards

    model = Spiked(GRIPPER.primitive_widths)
    full_grid = PlannerConfig(grasps=1, rate_candidates_only=False)  # the spike is placed on the whole grid
    spiked = Planner(model, GRIPPER, cluttered.bin, full_grid).plan(frame).grasps[0]
    assert spiked.index == (k, m, i, j) and spiked.reward == 1.0
    smoothed = Planner(model, GRIPPER, cluttered.bin, PlannerConfig(grasps=1, smoothing=0.006)).plan(frame)
    top = smoothed.grasps[0]
    assert top.index[0] != k or max(abs(top.index[2] - i), abs(top.index[3] - j)) > 2
    assert top.reward == pytest.approx(float(smoothed.rewards[top.index]))
    with pytest.raises(ValueError, match="smoothing"):
        PlannerConfig(smoothing=-0.001)


@pytest.mark.parametrize("kind", ["heuristic", "network"])
def test_rating_only_the_candidates_gives_their_rewards_and_grasps_unchanged(cluttered, kind):
    if kind == "heuristic":
        model = HeightHeuristic(GRIPPER.primitive_widths)
    else:
        pytest.importorskip("torch")
        from binpick.model.backend import load_model
        from binpick.pretrained import model_path

        model = load_model(model_path("sim-6dof-v8"), backend="torch")
    frame = frame_of(cluttered)
    everywhere = Planner(model, GRIPPER, cluttered.bin, PlannerConfig(rate_candidates_only=False)).plan(frame)
    planner = Planner(model, GRIPPER, cluttered.bin, PlannerConfig(rate_candidates_only=True))
    candidates_only = planner.plan(frame)
    mask = candidates_only.allowed[:, None] & planner.fingers_inside
    assert 0 < mask.sum() < mask.size
    np.testing.assert_allclose(candidates_only.rewards[mask], everywhere.rewards[mask], rtol=0, atol=1e-6)
    assert (candidates_only.rewards == 0).sum() > (everywhere.rewards == 0).sum()  # cells never rated
    assert [g.index for g in candidates_only.grasps] == [g.index for g in everywhere.grasps]


def test_several_grasps_are_spread_over_the_bin_and_one_grasp_is_unchanged(cluttered):
    frame = frame_of(cluttered)
    model = HeightHeuristic(GRIPPER.primitive_widths)
    spread = Planner(model, GRIPPER, cluttered.bin, PlannerConfig(grasps=5)).plan(frame)
    close = Planner(model, GRIPPER, cluttered.bin, PlannerConfig(grasps=5, spread=0.0)).plan(frame)
    centres = np.array([[g.pose_plane.x, g.pose_plane.y] for g in spread.grasps])
    gaps = [np.linalg.norm(a - b) for i, a in enumerate(centres) for b in centres[i + 1 :]]
    assert len(spread.grasps) == 5 and min(gaps) >= 0.05  # the scene has room for five 5 cm apart
    assert [g.rank for g in spread.grasps] == list(range(5))
    assert spread.grasps[0].index == close.grasps[0].index  # the best grasp is the same either way
    assert all(a.reward >= b.reward for a, b in zip(spread.grasps, spread.grasps[1:]))  # greedy: still by reward
    assert not any(g.spread_fill_in for g in spread.grasps)
    # Asked for a spread the bin has no room for, the nearer grasps fill the list and say so.
    wide = Planner(model, GRIPPER, cluttered.bin, PlannerConfig(grasps=5, spread=0.2)).plan(frame)
    assert len(wide.grasps) == 5 and not wide.grasps[0].spread_fill_in
    assert any(g.spread_fill_in for g in wide.grasps) and wide.to_dict()["grasps"][-1]["spread_fill_in"]
    one = Planner(model, GRIPPER, cluttered.bin, PlannerConfig(grasps=1)).plan(frame)
    one_close = Planner(model, GRIPPER, cluttered.bin, PlannerConfig(grasps=1, spread=0.0)).plan(frame)
    assert [g.index for g in one.grasps] == [
        g.index for g in one_close.grasps
    ] and one.rejections == one_close.rejections


def test_a_box_taller_than_the_default_height_range_on_a_table_is_seen_and_grasped_whole():
    # No walls: the default range ends 15 cm above the table; the 16 cm box must not become unknown
    # (its outline would then look like a thin wall, and every grasp would straddle it).
    table = Bin((0.3, 0.3), 0.0)
    scene = SyntheticScene(table, (Box((0.0, 0.0, 0.08), (0.02, 0.015, 0.08)),))
    frame = scene.render(Camera(D435_640x480, look_at([0, 0, 0.6], [0, 0, 0])))
    planner = Planner(HeightHeuristic(GRIPPER.primitive_widths), GRIPPER, table)
    image = planner.orthographic(frame)
    top = image.height[
        image.spec.plane_to_pixel(0.0, 0.0)[0].astype(int), image.spec.plane_to_pixel(0.0, 0.0)[1].astype(int)
    ]
    assert top == pytest.approx(0.16, abs=0.003)
    result = planner.plan(frame)
    assert result.grasps
    for grasp in result.grasps:  # on the box's top, not straddling its outline
        assert abs(grasp.pose_plane.x) < 0.02 and abs(grasp.pose_plane.y) < 0.02
        assert grasp.pose_plane.z > 0.12


def test_planar_mode_reports_what_the_collision_model_flags():
    # A box against the +x wall and short fingers: upright, the palm would touch the wall.
    short = GRIPPER.with_short_fingers()
    scene = SyntheticScene(Bin(), (Box((0.125, 0.0, 0.015), (0.012, 0.02, 0.015)),))
    model = HeightHeuristic(short.primitive_widths)
    planar = Planner(model, short, scene.bin, PlannerConfig(mode="planar")).plan(frame_of(scene))
    assert planar.grasps and not any(g.collision_free for g in planar.grasps)
    assert json.loads(json.dumps(planar.to_dict()))["grasps"][0]["collision_free"] is False
    tilted = Planner(model, short, scene.bin, PlannerConfig(mode="6dof")).plan(frame_of(scene))
    assert tilted.grasps and all(g.collision_free for g in tilted.grasps)  # 6-DoF tilts away from the wall


def test_a_learned_lateral_model_plans_with_the_variant_it_rates_best(cluttered):
    torch = pytest.importorskip("torch")
    from binpick.lateral import LEARNED_VARIANTS
    from binpick.model.backend import RewardModel, TorchBackend
    from binpick.model.checkpoint import CheckpointMismatch, ModelCard
    from binpick.model.network import GraspNetwork, LayerSpec, architecture

    layers = (LayerSpec(4, 4, 1, 2), LayerSpec(4, 5), LayerSpec(4, 3, 2), LayerSpec(4, 3, 2), LayerSpec(4, 3))
    config = architecture("fast", layers=layers, primitives=4 * 6)
    torch.manual_seed(0)
    network = GraspNetwork(config).eval()
    with torch.no_grad():  # every "upright" channel (v = 1) rated far above the others
        network.body[-1].bias[1::6] += 3.0
    card = ModelCard(config, rotations=6, lateral_variants=LEARNED_VARIANTS)
    model = RewardModel(TorchBackend(network, "cpu"), card)
    frame = frame_of(cluttered)
    learned = Planner(model, GRIPPER, cluttered.bin, PlannerConfig(lateral_policy="learned")).plan(frame)
    assert learned.rewards.shape[1] == 4 * 6 and learned.grasps
    assert {g.lateral_variant for g in learned.grasps} == {"upright"}
    assert all(g.to_dict()["lateral_variant"] == "upright" for g in learned.grasps)
    margin = PlannerConfig(lateral_policy="learned", lateral_margin=1.0)  # no variant beats the model-based by 1
    cautious = Planner(model, GRIPPER, cluttered.bin, margin).plan(frame)
    assert cautious.grasps and {g.lateral_variant for g in cautious.grasps} == {"model"}
    k, primitive, i, j = cautious.grasps[0].index
    model_channel = primitive * 6  # channels are (primitive, variant) pairs; variant 0 is the model-based one
    assert cautious.grasps[0].reward == pytest.approx(float(cautious.rewards[k, model_channel, i, j]))  # not less 1
    model_based = Planner(model, GRIPPER, cluttered.bin).plan(frame)  # only the first variant's channels
    assert model_based.rewards.shape[1] == 4 and {g.lateral_variant for g in model_based.grasps} == {"model"}
    plain = RewardModel(model.backend, ModelCard(architecture("fast", layers=layers), rotations=6))
    with pytest.raises(CheckpointMismatch, match="no lateral variants"):
        Planner(plain, GRIPPER, cluttered.bin, PlannerConfig(lateral_policy="learned"))


def test_widest_penalty_orders_the_widest_opening_below_an_equally_rated_narrower_one(cluttered):
    torch = pytest.importorskip("torch")
    from binpick.errors import ConfigError
    from binpick.model.backend import RewardModel, TorchBackend
    from binpick.model.checkpoint import ModelCard
    from binpick.model.network import GraspNetwork, LayerSpec, architecture

    layers = (LayerSpec(4, 4, 1, 2), LayerSpec(4, 5), LayerSpec(4, 3, 2), LayerSpec(4, 3, 2), LayerSpec(4, 3))
    config = architecture("fast", layers=layers)
    torch.manual_seed(0)
    network = GraspNetwork(config).eval()
    with torch.no_grad():  # the widest opening (channel 3) rated a little above the others everywhere
        network.body[-1].bias[3] += 2.0
    model = RewardModel(TorchBackend(network, "cpu"), ModelCard(config, rotations=6))
    frame = frame_of(cluttered)
    plain = Planner(model, GRIPPER, cluttered.bin, PlannerConfig(grasps=5)).plan(frame)
    assert plain.grasps and {g.primitive for g in plain.grasps} == {3}
    penalised = Planner(model, GRIPPER, cluttered.bin, PlannerConfig(grasps=5, widest_penalty=1.0)).plan(frame)
    assert penalised.grasps and 3 not in {g.primitive for g in penalised.grasps}
    k, primitive, i, j = penalised.grasps[0].index
    assert penalised.grasps[0].reward == pytest.approx(float(penalised.rewards[k, primitive, i, j]))  # its own
    with pytest.raises(ConfigError, match="widest_penalty"):
        PlannerConfig(widest_penalty=-0.1)


def test_what_stands_beyond_a_fitted_rim_taller_than_it_is_an_obstacle_of_its_height():
    # The fit found a bin 4 cm too short: the 12 cm box standing just beyond its +x rim (8 cm) was
    # painted at the rim's height, and grasps beside that "wall" put the jaws into the box.
    real = Bin((0.36, 0.18), 0.08)
    scene = SyntheticScene(
        real, (Box((0.155, 0.0, 0.06), (0.015, 0.03, 0.06)), Box((0.0, 0.0, 0.02), (0.02, 0.02, 0.02)))
    )
    fitted = Bin((0.28, 0.18), 0.08)
    planner = Planner(HeightHeuristic(GRIPPER.primitive_widths), GRIPPER, fitted)
    image = planner.orthographic(scene.render(Camera(D435_640x480, look_at([0, 0, 0.6], [0, 0, 0]))))
    rows, cols = image.spec.plane_to_pixel(np.array([0.155]), np.array([0.0]))
    assert image.height[int(rows[0]), int(cols[0])] == pytest.approx(0.12, abs=0.004)  # the box, not the rim
    rows, cols = image.spec.plane_to_pixel(np.array([0.15]), np.array([0.08]))
    assert image.height[int(rows[0]), int(cols[0])] == pytest.approx(0.08)  # beyond the rim elsewhere: the rim
