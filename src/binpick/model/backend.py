"""Running psi: a torch backend (CPU or CUDA) and an ONNX Runtime backend (no torch needed).

Both map a batch (N, C, H, W) float32 of pre-rotated input images to raw outputs
(N, output_channels, H', W') float32; :class:`RewardModel` turns those into grasp probabilities.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..errors import MissingFileError, ModelError, UsageError
from .checkpoint import ONNX_FILE, ModelCard, read_card

__all__ = [
    "TorchBackend",
    "OnnxBackend",
    "RewardModel",
    "load_model",
    "load_reward_model",
    "export_onnx",
    "write_onnx",
    "BACKENDS",
]

BACKENDS = ("auto", "torch", "onnx")
"""Inference backends: ``auto`` takes ONNX Runtime where the folder has ``model.onnx`` and it is installed."""


class TorchBackend:
    """psi in torch; ``device`` ``cpu``, ``cuda`` or ``auto`` (CUDA when available)."""

    def __init__(self, network, device: str = "auto"):
        import torch

        if device == "auto":
            device = "cuda" if torch.cuda.is_available() else "cpu"
        self.device = device
        self.network = network.to(device).eval()
        self._torch = torch

    def __call__(self, batch: np.ndarray) -> np.ndarray:
        with self._torch.inference_mode():
            x = self._torch.from_numpy(np.ascontiguousarray(batch, dtype=np.float32)).to(self.device)
            return self.network(x).float().cpu().numpy()


class OnnxBackend:
    """psi in ONNX Runtime (CPU, or CUDA when onnxruntime-gpu offers it)."""

    def __init__(self, path: str | os.PathLike, threads: int | None = None):
        import onnxruntime

        options = onnxruntime.SessionOptions()
        if threads:
            options.intra_op_num_threads = threads
        providers = [
            p for p in ("CUDAExecutionProvider", "CPUExecutionProvider") if p in onnxruntime.get_available_providers()
        ]
        try:
            self.session = onnxruntime.InferenceSession(str(path), options, providers=providers)
        except (
            onnxruntime.capi.onnxruntime_pybind11_state.Fail,
            onnxruntime.capi.onnxruntime_pybind11_state.InvalidProtobuf,
            onnxruntime.capi.onnxruntime_pybind11_state.NoSuchFile,
        ) as error:
            first_line = str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__
            raise ModelError(
                f"{path}: not a readable ONNX model ({first_line}); export it again "
                "(binpick.model.backend.export_onnx) or delete it to plan with torch"
            ) from None
        self.device = self.session.get_providers()[0]
        self._input = self.session.get_inputs()[0].name

    def __call__(self, batch: np.ndarray) -> np.ndarray:
        return self.session.run(None, {self._input: np.ascontiguousarray(batch, dtype=np.float32)})[0]


class RewardModel:
    """A trained psi with its card: batch of rotated inputs -> rewards (N, M, H', W') in [0, 1]."""

    def __init__(self, backend, card: ModelCard):
        self.backend = backend
        self.card = card

    def outputs(self, batch: np.ndarray) -> np.ndarray:
        """Raw network outputs (N, output_channels, H', W')."""
        return self.backend(batch)

    def rewards(self, batch: np.ndarray) -> np.ndarray:
        logits = self.outputs(batch)[:, : self.card.network.primitives]
        return (1.0 / (1.0 + np.exp(-logits))).astype(np.float32)


def export_onnx(network, card: ModelCard, path: str | os.PathLike, image_size: int = 110) -> Path:
    """Export psi to ONNX with dynamic batch and image size; returns the file."""
    import torch

    path = Path(path)
    network = network.cpu().eval()
    dummy = torch.zeros(1, card.inputs.channels, image_size, image_size)
    torch.onnx.export(
        network,
        (dummy,),
        str(path),
        input_names=["images"],
        output_names=["outputs"],
        dynamic_axes={
            "images": {0: "batch", 2: "height", 3: "width"},
            "outputs": {0: "batch", 2: "out_height", 3: "out_width"},
        },
        opset_version=17,
        dynamo=False,
    )
    import onnx

    from .checkpoint import CARD_BINDING, card_binding

    model = onnx.load(str(path))
    onnx.helper.set_model_props(model, {CARD_BINDING: card_binding(card)})
    onnx.save(model, str(path))
    return path


def load_model(folder: str | os.PathLike, backend: str = "auto", device: str = "auto") -> RewardModel:
    """A RewardModel from a checkpoint folder.

    ``backend``: ``torch``, ``onnx`` (needs ``model.onnx`` in the folder), or ``auto`` (ONNX Runtime
    when the folder has ``model.onnx`` and onnxruntime is installed, measured faster on CPU; else torch).
    """
    folder = Path(folder)
    card = read_card(folder)
    onnx_path = folder / ONNX_FILE
    if backend == "auto":
        import importlib.util

        backend = "onnx" if onnx_path.is_file() and importlib.util.find_spec("onnxruntime") else "torch"
    if backend == "onnx":
        if not onnx_path.is_file():
            raise MissingFileError(
                f"{onnx_path}: no such file; export it first (binpick.model.backend.export_onnx) or use --backend torch"
            )
        backend = OnnxBackend(onnx_path)
        _check_onnx(backend, card, onnx_path)
        return RewardModel(backend, card)
    if backend == "torch":
        from .checkpoint import load_checkpoint

        network, card = load_checkpoint(folder)
        return RewardModel(TorchBackend(network, device), card)
    raise UsageError(f"backend must be torch, onnx or auto, got {backend!r}")


def _check_onnx(backend: OnnxBackend, card: ModelCard, path: Path) -> None:
    """Raise ModelError when ``model.onnx`` does not fit the card: its input or output channels, or
    the card fields it was exported for (files exported before 0.2.0 carry none)."""
    from .checkpoint import CARD_BINDING, check_binding

    inputs, outputs = backend.session.get_inputs()[0].shape, backend.session.get_outputs()[0].shape
    expected = (card.inputs.channels, card.network.output_channels)
    if (inputs[1], outputs[1]) != expected:
        raise ModelError(
            f"{path}: takes {inputs[1]} and gives {outputs[1]} channels, the card says {expected[0]} and "
            f"{expected[1]}: this model.onnx belongs to another checkpoint (binpick export rewrites it)"
        )
    check_binding(card, backend.session.get_modelmeta().custom_metadata_map.get(CARD_BINDING), str(path))


def write_onnx(network, card: ModelCard, folder: str | os.PathLike, check: bool = True) -> Path | None:
    """Write ``folder/model.onnx`` for a torch network and, with ``check``, run ONNX Runtime on a
    random batch and compare its outputs with torch's (a ``ModelError`` beyond 1e-4).  Returns the
    file, or None where onnx or ONNX Runtime is not installed (planning then uses torch)."""
    import importlib.util
    import warnings

    if importlib.util.find_spec("onnxruntime") is None or importlib.util.find_spec("onnx") is None:
        return None
    path = Path(folder) / ONNX_FILE
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # torch's TorchScript-based exporter announces its deprecation
        export_onnx(network, card, path)
    if check:
        import torch

        batch = np.random.default_rng(0).random((2, card.inputs.channels, 70, 90), dtype=np.float32)
        with torch.inference_mode():
            expected = network.cpu().eval()(torch.from_numpy(batch)).numpy()
        got = OnnxBackend(path)(batch)
        if got.shape != expected.shape or float(np.abs(got - expected).max()) > 1e-4:
            raise ModelError(f"{path}: ONNX outputs differ from torch's ({got.shape} vs {expected.shape})")
    return path


def load_reward_model(name: str | os.PathLike, backend: str = "auto", gripper=None):
    """A reward model from a checkpoint folder, a shipped model's name, or ``heuristic`` (the
    model-free baseline for ``gripper``, a :class:`binpick.gripper.Gripper`; default: the default one)."""
    import importlib.util

    if str(name) == "heuristic":
        from ..gripper import Gripper
        from .heuristic import HeightHeuristic

        gripper = gripper or Gripper()
        return HeightHeuristic(
            gripper.primitive_widths, finger_thickness=gripper.finger_thickness, finger_width=gripper.finger_width
        )
    from ..pretrained import model_folder

    folder = model_folder(name)
    if importlib.util.find_spec("onnxruntime") is None and importlib.util.find_spec("torch") is None:
        raise UsageError("running a trained model needs ONNX Runtime or torch: pip install 'binpick[onnx]'")
    return load_model(folder, backend)
