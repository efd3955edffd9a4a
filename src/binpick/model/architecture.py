"""Architectures of psi as configuration (no torch here, so that a deployment can read model cards).

All convolutions are valid (no padding); ``receptive_field`` is the training window that gives one
output cell and ``stride`` the output stride (see :class:`binpick.window.PlanarGrid`).  The torch
module that builds a network from a :class:`NetworkConfig` is :mod:`binpick.model.network`.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from ..errors import ConfigError

__all__ = ["LayerSpec", "NetworkConfig", "ARCHITECTURES", "architecture"]


@dataclass(frozen=True)
class LayerSpec:
    """One valid convolution: output channels, kernel size, dilation, stride."""

    channels: int
    kernel: int
    dilation: int = 1
    stride: int = 1


@dataclass(frozen=True)
class NetworkConfig:
    """Architecture of psi.

    Attributes
    ----------
    name
        A label, written into checkpoints.
    input_channels
        4 for RGBD (height + RGB), 1 for depth only.
    layers
        The hidden convolutions; a final 1 x 1 convolution to the output channels follows.
    primitives
        M, the number of primitives (reward channels).
    dropout
        Dropout after each hidden layer, from the first to the last value (paper: 0.2 - 0.4).
    aux_lateral, aux_width
        Auxiliary heads (paper IV-E): the controller's (b, c) and the final gripper width, per primitive.
    """

    name: str
    layers: tuple[LayerSpec, ...]
    input_channels: int = 4
    primitives: int = 4
    dropout: tuple[float, float] = (0.2, 0.4)
    aux_lateral: bool = False
    aux_width: bool = False

    @property
    def receptive_field(self) -> int:
        """The input window [px] that gives one output cell."""
        field_size, jump = 1, 1
        for layer in self.layers:
            field_size += (layer.kernel - 1) * layer.dilation * jump
            jump *= layer.stride
        return field_size

    @property
    def stride(self) -> int:
        jump = 1
        for layer in self.layers:
            jump *= layer.stride
        return jump

    @property
    def output_channels(self) -> int:
        return self.primitives * (1 + 2 * self.aux_lateral + self.aux_width)

    def output_size(self, input_size: int) -> int:
        """Output side for a square input of ``input_size`` px (valid convolutions)."""
        size = input_size
        for layer in self.layers:
            size = (size - layer.dilation * (layer.kernel - 1) - 1) // layer.stride + 1
        return size


def _paper() -> tuple[LayerSpec, ...]:
    # 8 dilated valid convolutions (7 hidden + the 1x1 output), receptive field 32, ~300k parameters.
    return (
        LayerSpec(32, 5),
        LayerSpec(32, 5),
        LayerSpec(48, 5, 2),
        LayerSpec(48, 5, 2),
        LayerSpec(96, 3, 2),
        LayerSpec(96, 3),
        LayerSpec(128, 2),
    )


def _fast() -> tuple[LayerSpec, ...]:
    # Stride 2 from the first layer on: 4x fewer output cells; receptive field 32 (4 + 2 (4 + 4 + 4
    # + 2)); a fifth of the paper's parameters (its time against the paper's: docs/performance.md).
    return (LayerSpec(16, 4, 1, 2), LayerSpec(24, 5), LayerSpec(32, 3, 2), LayerSpec(48, 3, 2), LayerSpec(64, 3))


def _slim() -> tuple[LayerSpec, ...]:
    # The fast network's kernels, dilations and stride (receptive field 32, stride 2) with fewer
    # channels: 26k parameters (its time against fast's: docs/performance.md).  Trained by
    # distillation (binpick.learn.distill) from a fast model.
    return (LayerSpec(12, 4, 1, 2), LayerSpec(16, 5), LayerSpec(24, 3, 2), LayerSpec(32, 3, 2), LayerSpec(32, 3))


ARCHITECTURES = {
    "paper": NetworkConfig("paper", _paper()),
    "fast": NetworkConfig("fast", _fast()),
    "slim": NetworkConfig("slim", _slim()),
}


def architecture(name: str, **changes) -> NetworkConfig:
    """A named architecture (``paper``, ``fast``), optionally with fields replaced."""
    if name not in ARCHITECTURES:
        raise ConfigError(f"unknown architecture {name!r}; choose one of {sorted(ARCHITECTURES)}")
    return replace(ARCHITECTURES[name], **changes)
