"""An 8-bit copy of a split network, for speed on CPUs with integer dot products (AVX-512 VNNI).

ONNX Runtime's static quantization (QDQ format): the convolutions' and matrix products' weights
per output channel as int8, their inputs as uint8 with ranges calibrated on feeds the planner gave
the network (window (1, C, H, W) float32 and its gather indices, as :class:`OnnxSplit` feeds them).
The grasp probabilities move by a few thousandths (see docs/experiments.md, "An int8 split
network"); a quantized file is only shipped after the paired comparison there.  Needs ``onnx``
and ``onnxruntime`` (extra ``onnx``).
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from .checkpoint import CARD_BINDING, SPLIT_INT8_FILE, SPLIT_ONNX_FILE, record_file_digests

__all__ = ["SPLIT_INT8_FILE", "quantize_split", "int8_preferred"]

QUANTIZED_OPS = ("Conv", "MatMul", "Gemm")
"""Operators given 8-bit weights: the trunk's convolutions and the sparse head's matrix products."""


def quantize_split(folder: str | os.PathLike, feeds: list[dict]) -> Path:
    """Write ``folder/split.int8.onnx`` from ``folder/split.onnx`` calibrated on ``feeds`` ({input
    name: array}, one per network run), carry the card binding over and record its SHA-256 in the
    card; returns the file."""
    import onnx
    from onnxruntime.quantization import CalibrationDataReader, QuantFormat, QuantType, quantize_static
    from onnxruntime.quantization.shape_inference import quant_pre_process

    class _Feeds(CalibrationDataReader):
        def __init__(self):
            self._next = iter(feeds)

        def get_next(self):
            return next(self._next, None)

    folder = Path(folder)
    source, target = folder / SPLIT_ONNX_FILE, folder / SPLIT_INT8_FILE
    with tempfile.TemporaryDirectory() as scratch:
        prepared = Path(scratch) / "prepared.onnx"
        quant_pre_process(str(source), str(prepared))
        quantize_static(
            str(prepared), str(target), _Feeds(), quant_format=QuantFormat.QDQ, per_channel=True,
            activation_type=QuantType.QUInt8, weight_type=QuantType.QInt8, op_types_to_quantize=list(QUANTIZED_OPS),
        )  # fmt: skip
    binding = {p.key: p.value for p in onnx.load(str(source)).metadata_props}.get(CARD_BINDING)
    if binding is not None:
        model = onnx.load(str(target))
        onnx.helper.set_model_props(model, {CARD_BINDING: binding})
        onnx.save(model, str(target))
    record_file_digests(folder, (SPLIT_INT8_FILE,))
    return target


def int8_preferred() -> bool:
    """Whether 8-bit inference runs as measured here: an x86 CPU with AVX-512 VNNI or AVX-VNNI
    (read from ``/proc/cpuinfo``; elsewhere, or where it cannot be read, the 32-bit network runs:
    without VNNI ONNX Runtime's u8 x s8 products may saturate, which was not measured)."""
    try:
        flags = Path("/proc/cpuinfo").read_text().split()
    except OSError:
        return False
    return "avx512_vnni" in flags or "avx_vnni" in flags
