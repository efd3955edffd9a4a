"""The grasp reward network psi: fully convolutional, one output channel per primitive.

Trained on windows s' (paper: 32 x 32 px) whose reward is a single number per primitive, applied
at inference to whole pre-rotated images, where it slides like a window: a w x w input gives 1 x 1
outputs, an S x S input (S - w) / s + 1 per side for output stride s.  All convolutions are valid
(no padding), which is what makes output cell (i, j) exactly the window at pixels [i s, i s + w)
(see :class:`binpick.window.PlanarGrid`).

Each layer but the last is conv -> leaky ReLU (0.2) -> batch norm -> dropout, as in the paper.
The last layer's channels are: M reward logits (sigmoid gives the grasp probability), then
optionally the auxiliary regressions of paper IV-E: 2 M lateral angles (b, c) and M final widths.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import torch
from torch import nn

__all__ = ["LayerSpec", "NetworkConfig", "GraspNetwork", "ARCHITECTURES", "architecture"]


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
    return (LayerSpec(32, 5), LayerSpec(32, 5), LayerSpec(48, 5, 2), LayerSpec(48, 5, 2),
            LayerSpec(96, 3, 2), LayerSpec(96, 3), LayerSpec(128, 2))


def _fast() -> tuple[LayerSpec, ...]:
    # Stride 2 from the first layer on: 4x fewer output cells; receptive field 32 (4 + 2 (4 + 4 + 4
    # + 2)); a fifth of the paper's parameters.  Measured with ONNX Runtime on 2 cores, 12 rotations
    # of 140 px: 58 ms (20 rotations: 97 ms; the paper net at 20 x 110 px: 1.0 s).
    return (LayerSpec(16, 4, 1, 2), LayerSpec(24, 5), LayerSpec(32, 3, 2), LayerSpec(48, 3, 2), LayerSpec(64, 3))


ARCHITECTURES = {
    "paper": NetworkConfig("paper", _paper()),
    "fast": NetworkConfig("fast", _fast()),
}


def architecture(name: str, **changes) -> NetworkConfig:
    """A named architecture (``paper``, ``fast``), optionally with fields replaced."""
    if name not in ARCHITECTURES:
        raise ValueError(f"unknown architecture {name!r}; choose one of {sorted(ARCHITECTURES)}")
    return replace(ARCHITECTURES[name], **changes)


class GraspNetwork(nn.Module):
    """psi: (B, C, H, W) float32 input -> (B, output_channels, H', W') raw outputs.

    Use :meth:`rewards` for grasp probabilities (sigmoid of the first M channels).
    """

    def __init__(self, config: NetworkConfig):
        super().__init__()
        self.config = config
        layers: list[nn.Module] = []
        channels = config.input_channels
        count = len(config.layers)
        for index, spec in enumerate(config.layers):
            rate = config.dropout[0] + (config.dropout[1] - config.dropout[0]) * index / max(count - 1, 1)
            layers += [
                nn.Conv2d(channels, spec.channels, spec.kernel, stride=spec.stride, dilation=spec.dilation),
                nn.LeakyReLU(0.2),
                nn.BatchNorm2d(spec.channels),
                nn.Dropout2d(rate),
            ]
            channels = spec.channels
        layers.append(nn.Conv2d(channels, config.output_channels, 1))
        self.body = nn.Sequential(*layers)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.body(x)

    def rewards(self, x: torch.Tensor) -> torch.Tensor:
        """(B, M, H', W') grasp probabilities in [0, 1]."""
        return torch.sigmoid(self.forward(x)[:, : self.config.primitives])

    def parameter_count(self) -> int:
        return sum(p.numel() for p in self.parameters())
