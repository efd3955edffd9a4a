"""Rating only the candidate cells: folded batch norms, the split network, its ONNX file, the planner."""

from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from binpick.model import sparse  # noqa: E402
from binpick.model.checkpoint import ModelCard, save_checkpoint  # noqa: E402
from binpick.model.network import (  # noqa: E402
    GraspNetwork,
    InferenceGraspNetwork,
    LayerSpec,
    SplitGraspNetwork,
    architecture,
)
from binpick.model.sparse import gather_indices, head_layers, rate_candidates  # noqa: E402

SMALL = architecture(
    "fast", layers=(LayerSpec(4, 4, 1, 2), LayerSpec(6, 5), LayerSpec(5, 3, 2), LayerSpec(7, 3, 2), LayerSpec(6, 3))
)


def _trained_looking(config, seed: int = 0) -> GraspNetwork:
    """A network in eval mode whose batch norms have non-trivial statistics (so folding matters)."""
    torch.manual_seed(seed)
    network = GraspNetwork(config)
    with torch.no_grad():
        for module in network.modules():
            if isinstance(module, torch.nn.BatchNorm2d):
                module.running_mean.uniform_(-0.5, 0.5)
                module.running_var.uniform_(0.2, 3.0)
                module.weight.uniform_(0.5, 1.5)
                module.bias.uniform_(-0.3, 0.3)
    return network.eval()


@pytest.mark.parametrize("config", [SMALL, architecture("paper", layers=architecture("paper").layers)])
def test_folded_and_split_networks_give_the_whole_networks_outputs(config):
    network = _trained_looking(config)
    image = torch.rand(1, 4, 60, 52)
    with torch.inference_mode():
        expected = network(image)[0]  # (M, H', W')
        torch.testing.assert_close(InferenceGraspNetwork(network)(image)[0], expected, atol=1e-5, rtol=1e-4)
        wanted = np.random.default_rng(1).random(expected.shape[1:]) < 0.25
        wanted[0, 0] = wanted[-1, -1] = True  # the corners reach the window's edges
        indices = [torch.from_numpy(i) for i in gather_indices(wanted, head_layers(config))]
        got = SplitGraspNetwork(network)(image, *indices)
    assert got.shape == (int(wanted.sum()), config.output_channels)
    torch.testing.assert_close(got, expected[:, torch.from_numpy(wanted)].T, atol=1e-5, rtol=1e-4)


def test_a_network_with_a_stride_in_its_last_layers_is_not_split():
    strided = architecture("fast", layers=SMALL.layers[:-1] + (LayerSpec(6, 3, 1, 2),))
    assert head_layers(strided) is None
    with pytest.raises(ValueError, match="cannot be split"):
        SplitGraspNetwork(GraspNetwork(strided))


def test_gather_indices_read_exactly_what_each_kernel_reads():
    layers = (sparse.HeadLayer(3, 2), sparse.HeadLayer(1))
    wanted = np.zeros((4, 5), dtype=bool)
    wanted[1, 3] = True
    first, last = gather_indices(wanted, layers)
    trunk_width = 5 + 4  # the wanted cells grown by the 3 x 3 kernel of dilation 2
    rows, cols = np.divmod(first, trunk_width)
    assert sorted(zip(rows.tolist(), cols.tolist())) == [(1 + 2 * i, 3 + 2 * j) for i in range(3) for j in range(3)]
    assert last.tolist() == [0]
    # The compiled gather, its Python source and its NumPy version (where numba does not run) agree.
    computed = np.random.default_rng(7).random((6, 7)) < 0.4
    position = np.arange(10 * 11, dtype=np.int64).reshape(10, 11)
    results = []
    for gather in (sparse._gather_layer, sparse._gather_layer_py, sparse._gather_layer_numpy):
        indices, rows = np.empty(int(computed.sum()) * 9, np.int64), np.empty(computed.shape, np.int64)
        gather(computed, position, 3, 2, indices, rows)
        results.append((indices, rows))
    for other in results[1:]:
        np.testing.assert_array_equal(results[0][0], other[0])
        np.testing.assert_array_equal(results[0][1], other[1])


def test_onnx_split_file_is_written_checked_and_loaded_with_the_model(tmp_path):
    pytest.importorskip("onnxruntime")
    from binpick.model.backend import load_model, write_onnx

    network = _trained_looking(SMALL)
    card = ModelCard(SMALL, rotations=4)
    save_checkpoint(tmp_path, network, card)
    write_onnx(network, card, tmp_path)  # compares both files with torch
    assert (tmp_path / "split.onnx").is_file()
    onnx_model, torch_model = load_model(tmp_path, "onnx"), load_model(tmp_path, "torch", "cpu")
    window = np.random.default_rng(2).random((1, 4, 70, 64), dtype=np.float32)
    dense = torch_model.outputs(window)[0]
    wanted = np.random.default_rng(3).random(dense.shape[1:]) < 0.3
    indices = gather_indices(wanted, head_layers(SMALL))
    for model in (onnx_model, torch_model):
        np.testing.assert_allclose(model.split(window, indices), dense[:, wanted].T, atol=1e-4)
    workers = load_model(tmp_path, "onnx", threads=3).split  # three single-threaded sessions
    windows = [window[:, :, : 70 - 2 * n, :] for n in range(5)]
    wanted_of = [np.ones((dense.shape[1] - n, dense.shape[2]), dtype=bool) for n in range(5)]
    rated = workers.map(lambda n: workers(windows[n], gather_indices(wanted_of[n], head_layers(SMALL))), range(5))
    for n, values in enumerate(rated):  # in order, each box's own cells
        assert values.shape == (wanted_of[n].size, SMALL.output_channels)
        expected = dense[:, : dense.shape[1] - n].reshape(SMALL.output_channels, -1).T
        np.testing.assert_allclose(values, expected, atol=1e-4)
    (tmp_path / "split.onnx").unlink()
    assert load_model(tmp_path, "onnx").split is None  # a folder exported before 0.3.0


def test_rate_candidates_gives_the_whole_networks_rewards_at_the_wanted_cells(monkeypatch):
    network = _trained_looking(SMALL)
    split, stride, window = SplitGraspNetwork(network), SMALL.stride, SMALL.receptive_field
    stack = np.random.default_rng(4).random((3, 90, 90, 4), dtype=np.float32)
    with torch.inference_mode():
        whole = network(torch.from_numpy(np.moveaxis(stack, -1, 1).copy())).numpy()
    cells = np.random.default_rng(5).random((3,) + whole.shape[2:]) < 0.1
    cells[1] = False  # a rotation without candidates

    def rate_window(crop):
        with torch.inference_mode():
            return network(torch.from_numpy(crop)).numpy()

    def rate_cells(crop, indices):
        with torch.inference_mode():
            return split(torch.from_numpy(crop), *[torch.from_numpy(i) for i in indices]).numpy()

    channels = SMALL.output_channels
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(2) as pool:
        for threshold, parallel in ((1.0, None), (1.0, pool.map), (0.0, None)):  # split, split in threads, whole
            monkeypatch.setattr(sparse, "SPLIT_BELOW", threshold)
            layers = head_layers(SMALL)
            rated = rate_candidates(rate_window, rate_cells, stack, cells, stride, window, layers, channels, parallel)
            wanted = np.broadcast_to(cells[:, None], rated.shape)
            np.testing.assert_allclose(rated[wanted], whole[wanted], atol=1e-5)
            assert not rated[1].any()


def test_the_planner_returns_the_same_grasps_with_the_split_network(monkeypatch):
    from binpick.camera import Camera, D435_640x480, look_at
    from binpick.gripper import Gripper
    from binpick.model.backend import RewardModel, TorchBackend, TorchSplit
    from binpick.planner import Planner
    from binpick.synthetic import SyntheticScene
    from binpick.workspace import Bin

    bin = Bin((0.4, 0.3), 0.1)
    scene = SyntheticScene.random(np.random.default_rng(6), 12, bin)
    frame = scene.render(Camera(D435_640x480, look_at((0.0, 0.0, 0.5), (0.0, 0.0, 0.0))))
    network = _trained_looking(SMALL, seed=3)
    card = ModelCard(SMALL, rotations=6)
    whole = RewardModel(TorchBackend(network, "cpu"), card)
    split = RewardModel(whole.backend, card, TorchSplit(network))
    monkeypatch.setattr(sparse, "SPLIT_BELOW", 1.0)  # split whatever the bin holds
    a, b = (Planner(model, Gripper(), bin).plan(frame) for model in (whole, split))
    assert a.grasps and [g.index for g in a.grasps] == [g.index for g in b.grasps]
    candidates = b.rewards > 0
    assert candidates.sum() < a.rewards.size / 2  # the split rated only the candidates
    np.testing.assert_allclose(b.rewards[candidates], a.rewards[candidates], atol=1e-5)


REALDATA = Path(__file__).resolve().parents[1] / ".." / "shared" / "realdata" / "arc"


@pytest.mark.realdata
@pytest.mark.skipif(not REALDATA.is_dir(), reason="../shared/realdata is not here")
@pytest.mark.parametrize("camera", [0, 1])
def test_the_split_network_plans_real_frames_as_the_whole_network(camera, monkeypatch):
    pytest.importorskip("onnxruntime")
    from binpick import config
    from binpick.frame import assemble_frame, read_color, read_depth, read_intrinsics, read_pose
    from binpick.gripper import Gripper
    from binpick.model.backend import RewardModel, load_model
    from binpick.planner import Planner
    from binpick.pretrained import model_path
    from binpick.workspace import Bin

    stem = REALDATA / "parallel-jaw-grasping_"
    raw = read_depth(f"{stem}input-{camera}.depth.png")
    intrinsics = read_intrinsics(f"{stem}camera-{camera}.intrinsics.txt", raw.shape)
    pose, color = read_pose(f"{stem}camera-{camera}.pose.txt"), read_color(f"{stem}input-{camera}.color.png")
    frame = assemble_frame(raw, intrinsics, "0.1mm", pose, color)
    bin = config.load(Bin, Path(__file__).parent / "data" / f"arc_camera{camera}_bin.json")
    model = load_model(model_path("sim-6dof-v8"), "onnx")
    assert model.split is not None  # the shipped model comes with its split network
    monkeypatch.setattr(sparse, "SPLIT_BELOW", 1.0)
    split, whole = (Planner(m, Gripper(), bin).plan(frame) for m in (model, RewardModel(model.backend, model.card)))
    assert split.grasps and [g.index for g in split.grasps] == [g.index for g in whole.grasps]
    rated = split.rewards > 0
    np.testing.assert_allclose(split.rewards[rated], whole.rewards[rated], atol=1e-5)
