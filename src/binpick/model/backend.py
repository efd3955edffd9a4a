"""Running psi: a torch backend (CPU or CUDA) and an ONNX Runtime backend (no torch needed).

Both map a batch (N, C, H, W) float32 of pre-rotated input images to raw outputs
(N, output_channels, H', W') float32; :class:`RewardModel` turns those into grasp probabilities.
"""

from __future__ import annotations

import os
import queue
import threading
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from ..errors import MissingFileError, ModelError, UsageError
from .checkpoint import ONNX_FILE, SPLIT_ONNX_FILE, ModelCard, check_file_digest, read_card, record_file_digests
from .quantize import SPLIT_INT8_FILE, int8_preferred

__all__ = [
    "TorchBackend",
    "OnnxBackend",
    "OnnxSplit",
    "TorchSplit",
    "RewardModel",
    "load_model",
    "load_reward_model",
    "export_onnx",
    "export_split_onnx",
    "write_onnx",
    "BACKENDS",
]

BACKENDS = ("auto", "torch", "onnx")
"""Inference backends: ``auto`` takes ONNX Runtime where the folder has ``model.onnx`` and it is
installed (with ``split.int8.onnx`` where present and the CPU has VNNI), ``onnx`` its 32-bit files."""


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


def _onnx_session(path: str | os.PathLike, threads: int | None):
    """An ONNX Runtime session for ``path`` (CUDA first where offered); ModelError if unreadable."""
    import onnxruntime

    options = onnxruntime.SessionOptions()
    if threads:
        options.intra_op_num_threads = threads
    # Threads spin between the operators of a run (much faster than sleeping: off, inference took
    # 1.4x as long) but stop when it ends, so that the decoding, adaption and the next request's
    # work do not compete with idle spinning threads on a small machine.
    options.add_session_config_entry("session.force_spinning_stop", "1")
    providers = [
        p for p in ("CUDAExecutionProvider", "CPUExecutionProvider") if p in onnxruntime.get_available_providers()
    ]
    try:
        return onnxruntime.InferenceSession(str(path), options, providers=providers)
    except (
        onnxruntime.capi.onnxruntime_pybind11_state.Fail,
        onnxruntime.capi.onnxruntime_pybind11_state.InvalidArgument,  # an empty file: "No graph was found"
        onnxruntime.capi.onnxruntime_pybind11_state.InvalidProtobuf,
        onnxruntime.capi.onnxruntime_pybind11_state.NoSuchFile,
    ) as error:
        first_line = str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__
        raise ModelError(
            f"{path}: not a readable ONNX model ({first_line}); export it again "
            "(binpick.model.backend.export_onnx) or delete it to plan with torch"
        ) from None


class _SessionPool:
    """ONNX Runtime sessions of one model file and the threads that run them.

    On the CPU: one single-threaded session per worker (``threads``, default: every core); a run
    takes a session no other thread is running, and :meth:`map` runs calls on the workers'
    threads.  Many small runs (candidate boxes) split between sessions measured faster than each
    run's operators split between intra-op threads (docs/performance.md).  On a GPU: one session,
    no threads.
    """

    def __init__(self, path: str | os.PathLike, threads: int | None = None):
        first = _onnx_session(path, 1)
        on_gpu = first.get_providers()[0] != "CPUExecutionProvider"
        self.workers = 1 if on_gpu else max(1, threads or os.cpu_count() or 1)
        self.session = first if not on_gpu else _onnx_session(path, threads)
        self._free: queue.SimpleQueue = queue.SimpleQueue()
        for session in [self.session] + [_onnx_session(path, 1) for _ in range(self.workers - 1)]:
            self._free.put(session)
        self._worker = threading.local()
        self._pool = None
        if self.workers > 1:
            self._pool = ThreadPoolExecutor(self.workers, "binpick-onnx", lambda: setattr(self._worker, "inside", True))

    def run(self, feeds: dict[str, np.ndarray]) -> np.ndarray:
        """The first output of one run, on a session no other thread is running."""
        session = self._free.get()
        try:
            return session.run(None, feeds)[0]
        finally:
            self._free.put(session)

    def map(self, function, items) -> list:
        """``[function(item) for item in items]``, on the workers' threads where there are several
        (one after another when called from one of them: waiting on the pool there could deadlock)."""
        if self._pool is None or getattr(self._worker, "inside", False):
            return [function(item) for item in items]
        return list(self._pool.map(function, items))


class OnnxBackend:
    """psi in ONNX Runtime (CPU, or CUDA when onnxruntime-gpu offers it).

    On the CPU, single windows (the planner's candidate boxes, rated concurrently through
    :meth:`map`) run on one single-threaded session per core (:class:`_SessionPool`), and a batch
    of several on one session with intra-op threads: split into one chunk per core, a batch
    measured 2-3 % slower (docs/experiments.md).
    """

    def __init__(self, path: str | os.PathLike, threads: int | None = None):
        self.sessions = _SessionPool(path, threads)
        self.session = self.sessions.session
        self.device = self.session.get_providers()[0]
        self._batch_session = _onnx_session(path, threads) if self.sessions.workers > 1 else self.session
        self._input = self.session.get_inputs()[0].name

    def __call__(self, batch: np.ndarray) -> np.ndarray:
        feeds = {self._input: np.ascontiguousarray(batch, dtype=np.float32)}
        return self._batch_session.run(None, feeds)[0] if len(batch) > 1 else self.sessions.run(feeds)

    def map(self, function, items) -> list:
        """``[function(item) for item in items]`` on the sessions' threads (see :meth:`_SessionPool.map`)."""
        return self.sessions.map(function, items)


class OnnxSplit:
    """The split network (:class:`binpick.model.network.SplitGraspNetwork`) in ONNX Runtime:
    (window (1, C, H, W) float32, gather indices) -> (n, output_channels) float32.

    On the CPU it holds one single-threaded session per worker (``threads``, default: every core)
    and :meth:`map` rates boxes concurrently, one per worker: the per-box graphs are small, and
    splitting boxes between threads measured faster than splitting each box's operators.
    """

    def __init__(self, path: str | os.PathLike, threads: int | None = None):
        self.path = Path(path)
        """The file it runs (``split.onnx``, or ``split.int8.onnx``: 8-bit)."""
        self.sessions = _SessionPool(path, threads)
        self.session = self.sessions.session
        self._names = [tensor.name for tensor in self.session.get_inputs()]

    @property
    def hidden_layers(self) -> int:
        """Hidden layers in the head (one gather input per head layer, the 1 x 1 output's included)."""
        return len(self._names) - 2

    def __call__(self, window: np.ndarray, indices: list[np.ndarray]) -> np.ndarray:
        feeds = {self._names[0]: np.ascontiguousarray(window, dtype=np.float32)}
        feeds.update({name: np.asarray(index, dtype=np.int64) for name, index in zip(self._names[1:], indices)})
        return self.sessions.run(feeds)

    def map(self, function, items) -> list:
        """``[function(item) for item in items]``, on the workers' threads where there are several."""
        return self.sessions.map(function, items)


class TorchSplit:
    """The split network in torch, on the device of the network it is built from."""

    def __init__(self, network, device: str = "cpu"):
        import torch

        from .network import SplitGraspNetwork

        self.network = SplitGraspNetwork(network).to(device)
        self.hidden_layers = self.network.layers - 1
        self.device = device
        self._torch = torch

    def __call__(self, window: np.ndarray, indices: list[np.ndarray]) -> np.ndarray:
        torch = self._torch
        with torch.inference_mode():
            tensors = [torch.from_numpy(np.ascontiguousarray(window, dtype=np.float32)).to(self.device)]
            tensors += [torch.from_numpy(np.asarray(index, dtype=np.int64)).to(self.device) for index in indices]
            return self.network(*tensors).float().cpu().numpy()


class RewardModel:
    """A trained psi with its card: batch of rotated inputs -> rewards (N, M, H', W') in [0, 1].

    ``split`` (optional): the same network split to rate only some output cells
    (:mod:`binpick.model.sparse`), an :class:`OnnxSplit` or :class:`TorchSplit`; the planner uses
    it where present.
    """

    def __init__(self, backend, card: ModelCard, split=None):
        self.backend = backend
        self.card = card
        self.split = split

    def outputs(self, batch: np.ndarray) -> np.ndarray:
        """Raw network outputs (N, output_channels, H', W')."""
        return self.backend(batch)

    def rewards(self, batch: np.ndarray) -> np.ndarray:
        logits = self.outputs(batch)[:, : self.card.network.primitives]
        return _probability(logits)

    def map(self, function, items) -> list:
        """``[function(item) for item in items]``, concurrently where the backend runs several
        sessions (ONNX Runtime on the CPU: the split network's, else the whole network's)."""
        concurrent = getattr(self.split, "map", None) or getattr(self.backend, "map", None)
        return concurrent(function, items) if concurrent is not None else [function(item) for item in items]

    def cell_rewards(self, window: np.ndarray, indices: list[np.ndarray]) -> np.ndarray:
        """(n, M) float32 rewards at the cells the gather ``indices`` name, by the split network
        (:func:`binpick.model.sparse.gather_indices`; only where ``split`` is set)."""
        return _probability(self.split(window, indices)[:, : self.card.network.primitives])


def _probability(logits: np.ndarray) -> np.ndarray:
    """float32 sigmoid of reward logits (any shape)."""
    return (1.0 / (1.0 + np.exp(-logits))).astype(np.float32)


def export_onnx(network, card: ModelCard, path: str | os.PathLike, image_size: int = 110) -> Path:
    """Export psi to ONNX (batch norms folded, :class:`~binpick.model.network.InferenceGraspNetwork`)
    with dynamic batch and image size; returns the file."""
    import torch

    from .network import InferenceGraspNetwork

    path = Path(path)
    dummy = torch.zeros(1, card.inputs.channels, image_size, image_size)
    torch.onnx.export(
        InferenceGraspNetwork(network.cpu().eval()),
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
    _bind_to_card(path, card)
    return path


def _bind_to_card(path: Path, card: ModelCard) -> None:
    """Write the card fields into the ONNX file's metadata (checked when it is loaded)."""
    import onnx

    from .checkpoint import CARD_BINDING, card_binding

    model = onnx.load(str(path))
    onnx.helper.set_model_props(model, {CARD_BINDING: card_binding(card)})
    onnx.save(model, str(path))


def export_split_onnx(network, card: ModelCard, path: str | os.PathLike) -> Path:
    """Export psi split for rating only some cells (:class:`binpick.model.network.SplitGraspNetwork`)
    to ONNX, with dynamic window size and cell counts; returns the file."""
    import torch

    from .network import SplitGraspNetwork
    from .sparse import gather_indices, head_layers

    path = Path(path)
    split = SplitGraspNetwork(network.cpu().eval())
    layers = head_layers(card.network)
    wanted = np.ones((2, 2), dtype=bool)
    side = (2 - 1) * card.network.stride + card.network.receptive_field
    window = torch.zeros(1, card.inputs.channels, side, side)
    indices = tuple(torch.from_numpy(index) for index in gather_indices(wanted, layers))
    names = [f"index{n}" for n in range(len(indices))]
    torch.onnx.export(
        split,
        (window,) + indices,
        str(path),
        input_names=["window"] + names,
        output_names=["outputs"],
        dynamic_axes={
            "window": {2: "height", 3: "width"},
            **{name: {0: name} for name in names},
            "outputs": {0: "cells"},
        },
        opset_version=17,
        dynamo=False,
    )
    _bind_to_card(path, card)
    return path


def load_model(
    folder: str | os.PathLike, backend: str = "auto", device: str = "auto", threads: int | None = None
) -> RewardModel:
    """A RewardModel from a checkpoint folder.

    ``backend``: ``torch``, ``onnx`` (needs ``model.onnx`` in the folder), or ``auto`` (ONNX Runtime
    when the folder has ``model.onnx`` and onnxruntime is installed, measured faster on CPU; else
    torch).  The split network comes along where the folder has ``split.onnx`` (ONNX) or the
    architecture can be split (torch); ``auto`` takes its 8-bit copy ``split.int8.onnx`` instead
    where the folder has one and the CPU has integer dot products (:func:`int8_preferred`).
    ``threads``: ONNX Runtime's intra-op threads (default: all cores).
    """
    folder = Path(folder)
    card = read_card(folder)
    onnx_path = folder / ONNX_FILE
    int8 = backend == "auto" and (folder / SPLIT_INT8_FILE).is_file() and int8_preferred()
    if backend == "auto":
        import importlib.util

        backend = "onnx" if onnx_path.is_file() and importlib.util.find_spec("onnxruntime") else "torch"
    if backend == "onnx":
        if not onnx_path.is_file():
            raise MissingFileError(
                f"{onnx_path}: no such file; export it first (binpick.model.backend.export_onnx) or use --backend torch"
            )
        check_file_digest(card, onnx_path)
        dense = OnnxBackend(onnx_path, threads)
        _check_onnx(dense.session, card, onnx_path)
        split_path = folder / (SPLIT_INT8_FILE if int8 else SPLIT_ONNX_FILE)
        if split_path.is_file():
            check_file_digest(card, split_path)
        split = OnnxSplit(split_path, threads) if split_path.is_file() else None
        if split is not None:
            _check_onnx(split.session, card, split_path)
        return RewardModel(dense, card, split)
    if backend == "torch":
        from .checkpoint import load_checkpoint
        from .sparse import head_layers

        network, card = load_checkpoint(folder)
        dense = TorchBackend(network, device)
        split = TorchSplit(network, dense.device) if head_layers(card.network) else None
        return RewardModel(dense, card, split)
    raise UsageError(f"backend must be torch, onnx or auto, got {backend!r}")


def _check_onnx(session, card: ModelCard, path: Path) -> None:
    """Raise ModelError when an ONNX file does not fit the card: its input or output channels, or
    the card fields it was exported for (files exported before 0.2.0 carry none)."""
    from .checkpoint import CARD_BINDING, check_binding

    inputs, outputs = session.get_inputs()[0].shape, session.get_outputs()[0].shape
    given = outputs[1] if len(outputs) == 4 else outputs[-1]  # (N, C, H', W') dense, (n, C) split
    expected = (card.inputs.channels, card.network.output_channels)
    if (inputs[1], given) != expected:
        raise ModelError(
            f"{path}: takes {inputs[1]} and gives {given} channels, the card says {expected[0]} and "
            f"{expected[1]}: this file belongs to another checkpoint (binpick export rewrites it)"
        )
    check_binding(card, session.get_modelmeta().custom_metadata_map.get(CARD_BINDING), str(path))


def write_onnx(network, card: ModelCard, folder: str | os.PathLike, check: bool = True) -> Path | None:
    """Write ``folder/model.onnx`` for a torch network, and ``folder/split.onnx`` where its
    architecture can be split (:mod:`binpick.model.sparse`); with ``check``, run ONNX Runtime on a
    random window and compare both with torch (a ``ModelError`` beyond 1e-4).  Returns the dense
    file, or None where onnx or ONNX Runtime is not installed (planning then uses torch)."""
    import importlib.util
    import warnings

    from .sparse import head_layers

    if importlib.util.find_spec("onnxruntime") is None or importlib.util.find_spec("onnx") is None:
        return None
    path = Path(folder) / ONNX_FILE
    split_path = Path(folder) / SPLIT_ONNX_FILE
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # torch's TorchScript-based exporter announces its deprecation
        export_onnx(network, card, path)
        if head_layers(card.network):
            export_split_onnx(network, card, split_path)
        else:
            split_path.unlink(missing_ok=True)
    if check:
        _compare_with_torch(network, card, path, split_path if split_path.is_file() else None)
    record_file_digests(folder, (ONNX_FILE, SPLIT_ONNX_FILE) if split_path.is_file() else (ONNX_FILE,))
    return path


def _compare_with_torch(network, card: ModelCard, path: Path, split_path: Path | None) -> None:
    """ModelError where the ONNX files' outputs on a random window differ from torch's by > 1e-4."""
    import torch

    from .sparse import gather_indices, head_layers

    batch = np.random.default_rng(0).random((1, card.inputs.channels, 70, 90), dtype=np.float32)
    with torch.inference_mode():
        expected = network.cpu().eval()(torch.from_numpy(batch)).numpy()
    got = OnnxBackend(path)(batch)
    if got.shape != expected.shape or float(np.abs(got - expected).max()) > 1e-4:
        raise ModelError(f"{path}: ONNX outputs differ from torch's ({got.shape} vs {expected.shape})")
    if split_path is None:
        return
    wanted = np.random.default_rng(1).random(expected.shape[2:]) < 0.3
    got = OnnxSplit(split_path, threads=1)(batch, gather_indices(wanted, head_layers(card.network)))
    if float(np.abs(got - expected[0][:, wanted].T).max()) > 1e-4:
        raise ModelError(f"{split_path}: the split network's outputs differ from the whole network's")


def load_reward_model(name: str | os.PathLike, backend: str = "auto", gripper=None, threads: int | None = None):
    """A reward model from a checkpoint folder, a shipped model's name, or ``heuristic`` (the
    model-free baseline for ``gripper``, a :class:`binpick.gripper.Gripper`; default: the default one);
    ``threads``: ONNX Runtime's workers (default: every core; 1: one core per cell)."""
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
    if threads is not None and threads < 1:
        raise UsageError(f"--threads must be at least 1, got {threads}")
    return load_model(folder, backend, threads=threads)
