"""The 8-bit split network: written from planner-like feeds, bound to its card, taken by ``auto``
only where the CPU has integer dot products, never by ``onnx``; the shipped one close to its source."""

import json

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("onnxruntime")
pytest.importorskip("onnx")

from binpick.errors import ModelError  # noqa: E402
from binpick.model import backend  # noqa: E402
from binpick.model.checkpoint import ModelCard, save_checkpoint  # noqa: E402
from binpick.model.quantize import SPLIT_INT8_FILE, quantize_split  # noqa: E402
from binpick.model.sparse import gather_indices, head_layers  # noqa: E402
from test_sparse import SMALL, _trained_looking  # noqa: E402


def _feed(model, seed: int, shape=(1, 4, 70, 64)) -> tuple[np.ndarray, list]:
    """A random window and the gather indices of a random 30 % of its output cells."""
    rng = np.random.default_rng(seed)
    window = rng.random(shape, dtype=np.float32)
    wanted = rng.random(model.outputs(window)[0].shape[1:]) < 0.3
    return window, gather_indices(wanted, head_layers(SMALL))


pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    """A toy model folder with its split network quantized on four random feeds."""
    folder = tmp_path_factory.mktemp("int8")
    network, card = _trained_looking(SMALL), ModelCard(SMALL, rotations=4)
    save_checkpoint(folder, network, card)
    backend.write_onnx(network, card, folder)
    exact, feeds = backend.load_model(folder, "onnx"), []
    for seed in range(4):
        window, indices = _feed(exact, seed)
        names = exact.split._names
        feeds.append({names[0]: window, **{n: i.astype(np.int64) for n, i in zip(names[1:], indices)}})
    assert quantize_split(folder, feeds).name == SPLIT_INT8_FILE
    return folder


def test_the_int8_split_is_bound_and_close_to_its_source(folder, monkeypatch):
    exact = backend.load_model(folder, "onnx")
    assert SPLIT_INT8_FILE in json.loads((folder / "model.json").read_text())["file_sha256"]
    monkeypatch.setattr(backend, "int8_preferred", lambda: True)
    quick = backend.load_model(folder, "auto")
    assert quick.split.path.name == SPLIT_INT8_FILE and exact.split.path.name == "split.onnx"
    assert backend.load_model(folder, "onnx").split.path.name == "split.onnx"  # onnx: always the exact one
    window, indices = _feed(exact, 9)  # not a calibration feed
    ours, theirs = quick.split(window, indices), exact.split(window, indices)
    assert not np.array_equal(ours, theirs)  # it is the 8-bit network
    scale = np.abs(theirs).max()
    assert np.abs(ours - theirs).max() < 0.1 * scale
    monkeypatch.setattr(backend, "int8_preferred", lambda: False)
    assert backend.load_model(folder, "auto").split.path.name == "split.onnx"  # no VNNI: the exact one


def test_a_changed_int8_file_is_refused_in_one_line(folder, monkeypatch, tmp_path):
    import shutil

    copy = tmp_path / "copy"
    shutil.copytree(folder, copy)
    data = bytearray((copy / SPLIT_INT8_FILE).read_bytes())
    data[-1] ^= 1
    (copy / SPLIT_INT8_FILE).write_bytes(bytes(data))
    monkeypatch.setattr(backend, "int8_preferred", lambda: True)
    with pytest.raises(ModelError, match="split.int8.onnx: its SHA-256"):
        backend.load_model(copy, "auto")


def test_the_shipped_int8_split_rates_a_frame_as_its_source_does(monkeypatch):
    from binpick.pretrained import model_folder

    folder = model_folder("sim-6dof-v8")
    monkeypatch.setattr(backend, "int8_preferred", lambda: True)
    quick, exact = backend.load_model(folder, "auto"), backend.load_model(folder, "onnx")
    window = np.random.default_rng(4).random((1, 4, 120, 90), dtype=np.float32) * 0.5
    grid = exact.outputs(window)[0].shape[1:]
    indices = gather_indices(np.ones(grid, dtype=bool), head_layers(exact.card.network))
    ours, theirs = (1 / (1 + np.exp(-m.split(window, indices)[:, :4])) for m in (quick, exact))
    assert np.median(np.abs(ours - theirs)) < 0.01 and np.abs(ours - theirs).max() < 0.2
