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

import copy

import torch
from torch import nn

from .architecture import ARCHITECTURES, LayerSpec, NetworkConfig, architecture

__all__ = [
    "LayerSpec",
    "NetworkConfig",
    "GraspNetwork",
    "InferenceGraspNetwork",
    "SplitGraspNetwork",
    "folded_convolutions",
    "ARCHITECTURES",
    "architecture",
    "with_lateral_variants",
    "with_openings",
]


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


def folded_convolutions(network: GraspNetwork) -> list[nn.Conv2d]:
    """Copies of psi's convolutions with every batch norm (its eval statistics) folded into the
    convolution after it, so that conv -> leaky ReLU -> conv -> ... -> conv gives what ``network``
    gives in eval mode.  Exact because the convolutions are valid: a per-channel scale and shift of
    a layer's input is a scale of its weights and a change of its bias (no zero padding to shift).
    """
    modules = list(network.body)
    convolutions = [copy.deepcopy(m) for m in modules if isinstance(m, nn.Conv2d)]
    norms = [m for m in modules if isinstance(m, nn.BatchNorm2d)]
    with torch.no_grad():
        for norm, conv in zip(norms, convolutions[1:]):
            scale = norm.weight / torch.sqrt(norm.running_var + norm.eps)
            shift = norm.bias - norm.running_mean * scale
            conv.bias += (conv.weight * shift[None, :, None, None]).sum(dim=(1, 2, 3))
            conv.weight *= scale[None, :, None, None]
    return convolutions


def _with_activations(convolutions: list[nn.Conv2d]) -> list[nn.Module]:
    """conv -> leaky ReLU after each of ``convolutions``."""
    return [module for conv in convolutions for module in (conv, nn.LeakyReLU(0.2))]


class InferenceGraspNetwork(nn.Module):
    """psi for inference: the same outputs as a :class:`GraspNetwork` in eval mode, with its batch
    norms folded into the convolutions (:func:`folded_convolutions`; fewer operations to run)."""

    def __init__(self, network: GraspNetwork):
        super().__init__()
        convolutions = folded_convolutions(network)
        self.body = nn.Sequential(*_with_activations(convolutions[:-1]), convolutions[-1]).eval()

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.body(x)


class SplitGraspNetwork(nn.Module):
    """psi in eval mode, split for rating only some output cells (:mod:`binpick.model.sparse`).

    ``forward(window, *indices)``: the trunk runs on ``window`` (1, C, H, W) float32; each head
    layer gathers the rows ``indices[l]`` (:func:`binpick.model.sparse.gather_indices`) of the
    previous layer's cells, applies its kernel as one matrix product and (but the last) leaky ReLU.
    Batch norms are folded (:func:`folded_convolutions`).  Returns (n, output_channels) float32 raw
    outputs at the wanted cells.  Weights are copied: later training of ``network`` does not reach it.
    """

    def __init__(self, network: GraspNetwork):
        super().__init__()
        from .sparse import head_layers

        head = head_layers(network.config)
        if head is None:
            raise ValueError(f"the {network.config.name} network cannot be split (a stride in its last layers)")
        convolutions = folded_convolutions(network)
        trunk = len(convolutions) - len(head)
        self.trunk = nn.Sequential(*_with_activations(convolutions[:trunk])).eval()
        self.layers = len(head)
        for index, conv in enumerate(convolutions[trunk:]):
            # (k k C_in, C_out), rows in the gather order (kernel row, kernel column, channel).
            matrix = conv.weight.detach().permute(2, 3, 1, 0).reshape(-1, conv.weight.shape[0])
            self.register_buffer(f"matrix{index}", matrix.clone().contiguous())
            self.register_buffer(f"bias{index}", conv.bias.detach().clone())
        self.eval()

    def forward(self, window: torch.Tensor, *indices: torch.Tensor) -> torch.Tensor:
        features = self.trunk(window)  # (1, C, h, w)
        # (h w, C): one row per cell.  Permuting the batch of one (not indexing it) lets ONNX
        # Runtime fuse the permute into its layout change after the last convolution.
        rows = features.permute(0, 2, 3, 1).reshape(-1, features.shape[1])
        for index, gather in enumerate(indices):
            matrix = getattr(self, f"matrix{index}")
            rows = rows.index_select(0, gather).reshape(-1, matrix.shape[0]) @ matrix + getattr(self, f"bias{index}")
            if index < self.layers - 1:
                rows = nn.functional.leaky_relu(rows, 0.2)
        return rows


def with_lateral_variants(network: GraspNetwork, variants: int) -> GraspNetwork:
    """A copy of ``network`` whose every output channel is repeated ``variants`` times, primitive-major.

    The start of a learned-lateral model from a model-based one: reward channel m becomes the
    channels m * V + v for every variant v (and each auxiliary channel likewise), all with m's
    weights, so every variant is first rated as the model-based controller's grasp was and training
    tells them apart.  The hidden layers are shared unchanged.
    """
    return _with_primitives(network, [m for m in range(network.config.primitives) for _ in range(variants)])


def with_openings(network: GraspNetwork, widths: tuple[float, ...], new_widths: tuple[float, ...]) -> GraspNetwork:
    """A copy of the model-based ``network`` that rates the openings ``new_widths`` [m] instead of
    ``widths`` [m]: each new opening's output channels start as the nearest old opening's (a model
    of one gripper's openings begins a run over other grippers'); the hidden layers are shared."""
    if network.config.primitives != len(widths):
        raise ValueError(f"the network rates {network.config.primitives} openings, not {len(widths)}")
    nearest = [min(range(len(widths)), key=lambda m: (abs(widths[m] - width), m)) for width in new_widths]
    return _with_primitives(network, nearest)


def _with_primitives(network: GraspNetwork, sources: list[int]) -> GraspNetwork:
    """A copy of ``network`` with ``len(sources)`` primitives, new primitive j's output channels
    (reward and auxiliaries) copied from old primitive ``sources[j]``."""
    from dataclasses import replace

    old = network.config
    grown = GraspNetwork(replace(old, primitives=len(sources)))
    state = network.state_dict()
    last = f"body.{len(network.body) - 1}"
    source = _copied_channels(old, sources)
    state[f"{last}.weight"] = state[f"{last}.weight"][source].clone()
    state[f"{last}.bias"] = state[f"{last}.bias"][source].clone()
    grown.load_state_dict(state)
    return grown


def _copied_channels(config: NetworkConfig, sources: list[int]) -> torch.Tensor:
    """(new output channels,) int64: the old output channel each new one copies, in the layout
    [rewards | lateral (b, c) per channel | width per channel] of :class:`GraspNetwork`."""
    primitives = config.primitives
    groups = [(0, 1)]  # (first channel, channels per reward channel)
    if config.aux_lateral:
        groups.append((primitives, 2))
    if config.aux_width:
        groups.append((primitives * (3 if config.aux_lateral else 1), 1))
    index = []
    for start, per_channel in groups:
        for m in sources:
            index += [start + per_channel * m + k for k in range(per_channel)]
    return torch.tensor(index, dtype=torch.int64)
