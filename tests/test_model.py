"""The reward network, its losses, selection, checkpoints and backends (real code, toy sizes)."""

import dataclasses
import math

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from binpick.model.checkpoint import ModelCard, load_checkpoint, save_checkpoint  # noqa: E402
from binpick.model.inputs import InputConfig, network_input  # noqa: E402
from binpick.model.loss import class_weights, grasp_loss  # noqa: E402
from binpick.model.network import GraspNetwork, LayerSpec, architecture  # noqa: E402
from binpick.model.selection import non_maximum_suppression, select  # noqa: E402
from binpick.pretrained import SHIPPED  # noqa: E402
from binpick.window import PlanarGrid, default_angles  # noqa: E402

TINY = architecture(
    "fast", layers=(LayerSpec(4, 4, 1, 2), LayerSpec(4, 5), LayerSpec(4, 3, 2), LayerSpec(4, 3, 2), LayerSpec(4, 3))
)


@pytest.mark.parametrize("name", ["paper", "fast"])
def test_fully_convolutional_contract(name):
    config = architecture(name)
    network = GraspNetwork(config).eval()
    assert config.receptive_field == 32
    assert network(torch.zeros(2, 4, 32, 32)).shape == (2, 4, 1, 1)
    out = network(torch.zeros(3, 4, 110, 110))
    assert out.shape == (3, 4, config.output_size(110), config.output_size(110))
    assert config.output_size(110) == (110 - 32) // config.stride + 1


def test_paper_architecture_has_about_300k_parameters_and_8_layers():
    network = GraspNetwork(architecture("paper"))
    assert 270_000 < network.parameter_count() < 330_000
    convolutions = [m for m in network.modules() if isinstance(m, torch.nn.Conv2d)]
    assert len(convolutions) == 8
    assert any(c.dilation != (1, 1) for c in convolutions)
    kinds = [type(m).__name__ for m in network.body[:4]]
    assert kinds == ["Conv2d", "LeakyReLU", "BatchNorm2d", "Dropout2d"]  # the paper's order
    rates = [m.p for m in network.modules() if isinstance(m, torch.nn.Dropout2d)]
    assert math.isclose(rates[0], 0.2) and math.isclose(rates[-1], 0.4)


def test_auxiliary_heads_add_channels():
    config = architecture("fast", aux_lateral=True, aux_width=True)
    assert config.output_channels == 4 * 4
    assert GraspNetwork(config).eval()(torch.zeros(1, 4, 32, 32)).shape == (1, 16, 1, 1)


def test_output_cells_map_to_poses_for_the_network_strides():
    for name in ("paper", "fast"):
        config = architecture(name)
        grid = PlanarGrid(default_angles(6), 96, config.receptive_field, 320.0, config.stride)
        assert grid.output_size == config.output_size(96)
        k, i, j = (a.ravel() for a in np.indices(grid.shape))
        back = grid.index(*grid.pose(k, i, j))
        assert all(np.array_equal(u, v) for u, v in zip(back[:3], (k, i, j)))


@pytest.mark.slow  # 3 s: the fast tier is at its budget
def test_one_optimiser_step_lowers_the_loss_on_a_tiny_batch():
    torch.manual_seed(0)
    config = architecture("fast", aux_lateral=True, aux_width=True, dropout=(0.0, 0.0))
    network = GraspNetwork(config)
    x = torch.rand(16, 4, 32, 32)
    primitive = torch.randint(0, 4, (16,))
    reward = torch.randint(0, 2, (16,)).float()
    lateral = torch.rand(16, 2) - 0.5
    width = torch.rand(16) * 0.05
    weights = torch.from_numpy(class_weights(primitive.numpy(), reward.numpy(), 4))
    optimiser = torch.optim.Adam(network.parameters(), lr=1e-3)
    before, _ = grasp_loss(network(x), primitive, reward, 4, weights, lateral, width)
    optimiser.zero_grad()
    before.backward()
    optimiser.step()
    after, parts = grasp_loss(network(x), primitive, reward, 4, weights, lateral, width)
    assert after.detach().item() < before.detach().item()
    assert set(parts) == {"bce", "lateral_mse", "width_mse"}


def test_loss_uses_only_the_executed_primitive_channel():
    outputs = torch.tensor([[[[5.0]], [[-5.0]]]])  # primitive 0 says success, primitive 1 failure
    good, _ = grasp_loss(outputs, torch.tensor([0]), torch.tensor([1.0]), 2)
    bad, _ = grasp_loss(outputs, torch.tensor([1]), torch.tensor([1.0]), 2)
    assert float(good) < 0.01 < float(bad)


def test_class_weights_balance_primitives_by_mean_reward():
    primitives = np.array([0, 0, 0, 0, 1, 1])
    rewards = np.array([1, 0, 0, 0, 1, 1])
    weights = class_weights(primitives, rewards, 3)
    np.testing.assert_allclose(weights[0], [0.5 / 0.75, 0.5 / 0.25])
    np.testing.assert_allclose(weights[1], [0.5 / 0.02, 0.5 / 0.98])  # floored: never failed
    np.testing.assert_allclose(weights[2], [1.0, 1.0])  # no data


def test_network_input_marks_unknown_as_zero_and_keeps_the_floor_visible():
    height = np.array([[0.0, np.nan], [0.1, 0.5]], dtype=np.float32)
    color = np.full((2, 2, 3), 255, dtype=np.uint8)
    x = network_input(height, color, InputConfig())
    assert x.shape == (2, 2, 4)
    assert x[0, 1, 0] == 0 and x[0, 0, 0] > 0.05 and x[1, 1, 0] == 1.0
    assert (x[0, 1, 1:] == 0).all() and (x[0, 0, 1:] == 1).all()
    with pytest.raises(ValueError, match="colour"):
        network_input(height, None, InputConfig())


def test_selection_methods_honour_seeds_temperatures_and_masks():
    rng = np.random.default_rng
    rewards = np.linspace(0, 1, 200).reshape(2, 100)
    mask = np.ones_like(rewards, dtype=bool)
    mask[1, 90:] = False  # the best ten are forbidden
    greedy = select(rewards, "greedy", rng(0), mask)
    assert greedy[0] == 189 and 199 not in greedy and len(greedy) == 190
    for method in ("top_k", "boltzmann", "epsilon_greedy", "uniform"):
        a = select(rewards, method, rng(3), mask, count=20)
        b = select(rewards, method, rng(3), mask, count=20)
        np.testing.assert_array_equal(a, b)  # the same seed, the same order
        assert not set(a) & set(np.flatnonzero(~mask))
    top = select(rewards, "top_k", rng(1), mask, k=5)
    assert set(top[:5]) == set(greedy[:5]) and len(set(top)) == len(top)
    cold = np.mean([select(rewards, "boltzmann", rng(s), mask, count=1, temperature=0.01)[0] for s in range(50)])
    hot = np.mean([select(rewards, "boltzmann", rng(s), mask, count=1, temperature=10.0)[0] for s in range(50)])
    assert cold > 180 and hot < 150  # low temperature is greedy, high is nearly uniform
    eps = [select(rewards, "epsilon_greedy", rng(s), mask, count=1, epsilon=0.0)[0] for s in range(10)]
    assert set(eps) == {189}
    with pytest.raises(ValueError, match="temperature"):
        select(rewards, "boltzmann", rng(0), temperature=0.0)
    with pytest.raises(ValueError, match="unknown selection"):
        select(rewards, "best", rng(0))


def test_the_first_candidates_are_those_of_a_full_stable_sort_ties_included():
    generator = np.random.default_rng(5)
    # Coarse rewards give many ties, also at the cut between the kept and the dropped.
    rewards = np.round(generator.uniform(size=(3, 2, 40, 40)), 2)
    mask = generator.uniform(size=rewards.shape) < 0.6
    masked = rewards.ravel()[np.flatnonzero(mask.ravel())]
    full = np.flatnonzero(mask.ravel())[np.argsort(-masked, kind="stable")]
    for count in (1, 7, 100, 2000, full.size, full.size + 5):
        np.testing.assert_array_equal(
            select(rewards, "greedy", np.random.default_rng(0), mask, count=count), full[:count]
        )
    hot = select(rewards, "boltzmann", np.random.default_rng(2), mask, count=50, temperature=0.5)
    keys = masked / 0.5 - np.log(-np.log(np.random.default_rng(2).uniform(1e-12, 1.0, masked.size)))
    np.testing.assert_array_equal(hot, np.flatnonzero(mask.ravel())[np.argsort(-keys, kind="stable")[:50]])


def test_non_maximum_suppression_keeps_distant_candidates():
    positions = np.array([[0.0, 0.0], [0.005, 0.0], [0.02, 0.0], [0.021, 0.0]])
    kept = non_maximum_suppression(np.arange(4), positions, radius=0.01)
    np.testing.assert_array_equal(kept, [0, 2])


def test_safetensors_round_trip(tmp_path):
    network = GraspNetwork(TINY).eval()
    card = ModelCard(TINY, rotations=8, provenance={"command": "test"})
    save_checkpoint(tmp_path, network, card)
    assert not list(tmp_path.glob("*.pt")) and (tmp_path / "weights.safetensors").is_file()
    loaded, card2 = load_checkpoint(tmp_path)
    from binpick.info import provenance

    assert card2.provenance == {"command": "test", "binpick": provenance()}  # the code that wrote it, added
    assert card2 == dataclasses.replace(card, provenance=card2.provenance)
    x = torch.rand(2, 4, 40, 40)
    torch.testing.assert_close(loaded(x), network(x))


def test_onnx_equals_torch(tmp_path):
    pytest.importorskip("onnxruntime")
    from binpick.model.backend import export_onnx, load_model

    network = GraspNetwork(architecture("fast")).eval()
    card = ModelCard(architecture("fast"))
    save_checkpoint(tmp_path, network, card)
    export_onnx(network, card, tmp_path / "model.onnx")
    batch = np.random.default_rng(0).random((3, 4, 96, 96), dtype=np.float32)
    a = load_model(tmp_path, "torch", "cpu").outputs(batch)
    b = load_model(tmp_path, "onnx").outputs(batch)
    assert a.shape == b.shape == (3, 4, 33, 33)
    assert np.abs(a - b).max() < 1e-4


def test_onnx_sessions_per_core_give_the_same_outputs_and_nested_maps_run_in_place(tmp_path):
    pytest.importorskip("onnxruntime")
    from binpick.model.backend import export_onnx, load_model

    network = GraspNetwork(TINY).eval()
    card = ModelCard(TINY, rotations=8)
    save_checkpoint(tmp_path, network, card)
    export_onnx(network, card, tmp_path / "model.onnx")
    batch = np.random.default_rng(1).random((5, 4, 60, 60), dtype=np.float32)
    one, three = load_model(tmp_path, "onnx", threads=1), load_model(tmp_path, "onnx", threads=3)
    assert three.backend.sessions.workers == 3 and one.backend.sessions.workers == 1
    np.testing.assert_allclose(three.outputs(batch), one.outputs(batch), rtol=0, atol=1e-6)
    # a map called from a pool thread (a box rated inside a rated box) runs there instead of waiting on the pool
    single = [three.outputs(batch[j : j + 1]) for j in range(5)]  # on the single-threaded sessions
    np.testing.assert_allclose(np.concatenate(single), one.outputs(batch), rtol=0, atol=1e-6)
    nested = three.map(lambda k: three.map(lambda j: three.outputs(batch[j : j + 1]).sum(), range(k, k + 2)), range(4))
    assert np.allclose(nested, [[one.outputs(batch[j : j + 1]).sum() for j in range(k, k + 2)] for k in range(4)])


def test_weights_and_onnx_are_bound_to_their_card(tmp_path):
    pytest.importorskip("onnxruntime")
    import json

    from binpick.errors import ModelError
    from binpick.model.backend import load_model, write_onnx

    network = GraspNetwork(TINY).eval()
    save_checkpoint(tmp_path / "a", network, ModelCard(TINY, rotations=8))
    write_onnx(network, ModelCard(TINY, rotations=8), tmp_path / "a")
    card_path = tmp_path / "a" / "model.json"
    card = json.loads(card_path.read_text())
    card_path.write_text(json.dumps({**card, "rotations": 12}))  # rotations may change at planning time
    load_checkpoint(tmp_path / "a")
    load_model(tmp_path / "a", "onnx")
    card_path.write_text(json.dumps({**card, "pixels_per_metre": 400.0}))  # would move every grasp
    with pytest.raises(ModelError, match="differs in pixels_per_metre"):
        load_checkpoint(tmp_path / "a")
    with pytest.raises(ModelError, match="differs in pixels_per_metre"):
        load_model(tmp_path / "a", "onnx")
    card_path.write_text(json.dumps(card))
    depth_only = architecture("fast", layers=TINY.layers, input_channels=1)
    other = GraspNetwork(depth_only).eval()
    write_onnx(other, ModelCard(depth_only, InputConfig(channels=1), rotations=8), tmp_path / "a", check=False)
    with pytest.raises(ModelError, match="belongs to another checkpoint"):  # another network's model.onnx
        load_model(tmp_path / "a", "onnx")


def test_weights_are_bound_to_their_card_by_content(tmp_path):
    pytest.importorskip("onnxruntime")
    import shutil

    from binpick.errors import ModelError
    from binpick.model.backend import load_model, write_onnx

    for name, seed in (("a", 0), ("b", 1)):  # two checkpoints of one card: only the weights differ
        torch.manual_seed(seed)
        network = GraspNetwork(TINY).eval()
        save_checkpoint(tmp_path / name, network, ModelCard(TINY, rotations=8))
        write_onnx(network, ModelCard(TINY, rotations=8), tmp_path / name, check=False)
    load_checkpoint(tmp_path / "a")
    load_model(tmp_path / "a", "onnx")
    for part, backend in (("weights.safetensors", "torch"), ("model.onnx", "onnx"), ("split.onnx", "onnx")):
        shutil.copy(tmp_path / "a" / part, tmp_path / "kept")
        shutil.copy(tmp_path / "b" / part, tmp_path / "a" / part)  # the other checkpoint's file
        with pytest.raises(ModelError, match=f"{part}: its SHA-256 .* is not the"):
            load_model(tmp_path / "a", backend)
        (tmp_path / "a" / part).write_bytes(b"")  # an empty file
        with pytest.raises(ModelError, match=f"{part}: its SHA-256"):
            load_model(tmp_path / "a", backend)
        shutil.copy(tmp_path / "kept", tmp_path / "a" / part)
    load_model(tmp_path / "a", "onnx")


@pytest.mark.parametrize("name", SHIPPED)
def test_every_shipped_model_is_installed_with_its_run_config_and_learning_curve(name):
    import csv
    import json

    from binpick.pretrained import DEFAULT_FOR_KIND, model_path

    folder = model_path(name)
    network, card = load_checkpoint(folder)
    learn = json.loads((folder / "learn_config.json").read_text())
    assert learn["mode"] == card.trained_for  # the card says the mode its data were collected in
    for kind, default in DEFAULT_FOR_KIND.items():
        assert default != name or card.trained_for == kind  # the default for a mode was trained in it
    with open(folder / "curve.csv", newline="") as handle:
        curve = list(csv.DictReader(handle))
    assert int(curve[-1]["attempts"]) == card.provenance["attempts"]  # the weights are the curve's last point
    assert (folder / "model.onnx").is_file()
    from safetensors import safe_open

    from binpick.model.checkpoint import CARD_BINDING, file_sha256

    present = {p.name for p in folder.iterdir() if p.suffix in (".safetensors", ".onnx")}
    assert {part: file_sha256(folder / part) for part in present} == card.file_sha256  # every file bound
    with safe_open(str(folder / "weights.safetensors"), framework="pt") as handle:
        assert CARD_BINDING in handle.metadata()  # an edited card is caught with torch as with ONNX


def test_a_grown_network_rates_every_lateral_variant_as_its_primitive_was():
    torch = pytest.importorskip("torch")
    from binpick.model.network import GraspNetwork, architecture, with_lateral_variants

    for aux in (False, True):
        network = GraspNetwork(architecture("fast", primitives=3, aux_lateral=aux, aux_width=aux)).eval()
        grown = with_lateral_variants(network, 4).eval()
        x = torch.rand(2, 4, 40, 40)
        with torch.no_grad():
            old, new = network(x), grown(x)
        assert new.shape[1] == 4 * old.shape[1]
        for m in range(3):
            for v in range(4):
                torch.testing.assert_close(new[:, m * 4 + v], old[:, m])  # rewards
                if aux:
                    torch.testing.assert_close(new[:, 12 + 2 * (m * 4 + v)], old[:, 3 + 2 * m])  # b
                    torch.testing.assert_close(new[:, 48 - 12 + m * 4 + v], old[:, 9 + m])  # width


def test_a_network_of_other_openings_rates_each_new_one_as_its_nearest_old_one():
    torch = pytest.importorskip("torch")
    from binpick.model.network import GraspNetwork, architecture, with_openings

    for aux in (False, True):
        network = GraspNetwork(architecture("fast", primitives=3, aux_lateral=aux, aux_width=aux)).eval()
        grown = with_openings(network, (0.02, 0.05, 0.08), (0.025, 0.04, 0.07, 0.10)).eval()
        x = torch.rand(2, 4, 40, 40)
        with torch.no_grad():
            old, new = network(x), grown(x)
        nearest = (0, 1, 2, 2)  # 2.5 -> 2, 4 -> 5, 7 -> 8, 10 -> 8 cm
        assert new.shape[1] == (4 if not aux else 16)
        for j, m in enumerate(nearest):
            torch.testing.assert_close(new[:, j], old[:, m])  # rewards
            if aux:
                torch.testing.assert_close(new[:, 4 + 2 * j : 6 + 2 * j], old[:, 3 + 2 * m : 5 + 2 * m])  # b, c
                torch.testing.assert_close(new[:, 12 + j], old[:, 9 + m])  # width


def test_cards_with_lateral_variants_check_their_channels_and_keep_old_bindings():
    from binpick.errors import ConfigError
    from binpick.lateral import LEARNED_VARIANTS, LateralVariant
    from binpick.model.architecture import architecture
    from binpick.model.checkpoint import ModelCard, card_binding

    widths = (0.03, 0.05)
    card = ModelCard(architecture("fast", primitives=12), primitive_widths=widths, lateral_variants=LEARNED_VARIANTS)
    assert card.variant_count == 6 and "lateral_variants" in card_binding(card)
    assert "lateral_variants" not in card_binding(
        ModelCard(architecture("fast", primitives=2), primitive_widths=widths)
    )
    with pytest.raises(ConfigError, match="12 reward channels.*2 widths x 1"):
        ModelCard(architecture("fast", primitives=12), primitive_widths=widths)
    tilted_first = (LateralVariant("b+", b_offset=0.2),) + LEARNED_VARIANTS[1:]
    with pytest.raises(ConfigError, match="first lateral variant"):
        ModelCard(architecture("fast", primitives=12), primitive_widths=widths, lateral_variants=tilted_first)


def test_a_model_loads_with_one_thread_for_one_core_per_cell():
    pytest.importorskip("onnxruntime")
    from binpick.errors import UsageError
    from binpick.model.backend import load_reward_model

    model = load_reward_model("sim-6dof-v8", "onnx", threads=1)
    assert model.backend.sessions.workers == 1 and model.split.sessions.workers == 1
    with pytest.raises(UsageError, match="--threads must be at least 1"):
        load_reward_model("sim-6dof-v8", "onnx", threads=0)
