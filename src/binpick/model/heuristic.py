"""A model-free reward "network": grasp what stands highest between the jaws (a baseline).

It has the interface of :class:`binpick.model.backend.RewardModel` and the output geometry of a
fully convolutional network with a 32 px receptive field and stride 2, so the planner, the
benchmarks and ``binpick plan`` run with it before (or instead of) a trained model.  The reward of
a planar grasp is how much the surface at its centre stands above the highest of the spots where the
jaws come down (both ends and the middle of each jaw face),
1 - exp(-max(h_centre - max(h_left, h_right), 0) / 3 cm) (0 where any of the three is unknown):
the highest point, taken across its narrow side.
"""

from __future__ import annotations

import numpy as np

from .architecture import LayerSpec, NetworkConfig
from .checkpoint import ModelCard
from .inputs import InputConfig

__all__ = ["HeightHeuristic"]

_CONTRAST = 0.03  # [m] scale of the height above the jaw spots


class HeightHeuristic:
    """See the module docstring.  ``primitive_widths`` [m] and ``pixels_per_metre`` as the planner's."""

    def __init__(
        self,
        primitive_widths,
        pixels_per_metre: float = 320.0,
        finger_thickness: float = 0.01,
        rotations: int = 20,
        finger_width: float = 0.02,
    ):
        inputs = InputConfig(channels=1)
        # Stand-in architecture with the right receptive field (32) and stride (2); never run.
        layers = (LayerSpec(1, 4, 1, 2), LayerSpec(1, 5), LayerSpec(1, 3, 2), LayerSpec(1, 3, 2), LayerSpec(1, 3))
        network = NetworkConfig("height-heuristic", layers, input_channels=1, primitives=len(primitive_widths))
        self.card = ModelCard(
            network,
            inputs,
            pixels_per_metre,
            32,
            rotations,
            tuple(primitive_widths),
            "6dof",
            {"kind": "model-free baseline: highest point across its narrow side"},
        )
        self.finger_thickness = finger_thickness
        self.finger_width = finger_width

    def rewards(self, batch: np.ndarray) -> np.ndarray:
        """(N, M, H', W') from (N, C, H, W) inputs (channel 0: scaled height, 0 unknown)."""
        config = self.card.network
        stride, window = config.stride, config.receptive_field
        inputs = self.card.inputs
        height = batch[:, 0].astype(np.float64) * inputs.height_scale - inputs.height_offset
        height[batch[:, 0] <= 0] = np.nan
        rows_in, cols_in = batch.shape[-2:]
        row_centre = np.arange(config.output_size(rows_in)) * stride + (window - 1) / 2.0
        col_centre = np.arange(config.output_size(cols_in)) * stride + (window - 1) / 2.0
        rewards = np.zeros((batch.shape[0], config.primitives, row_centre.size, col_centre.size), dtype=np.float32)
        mid = height[:, np.rint(row_centre).astype(int)][:, :, np.rint(col_centre).astype(int)]
        face = 0.5 * self.finger_width * self.card.pixels_per_metre
        for m, width in enumerate(self.card.primitive_widths):
            offset = (0.5 * width + 0.5 * self.finger_thickness) * self.card.pixels_per_metre
            left = np.clip(np.rint(col_centre - offset).astype(int), 0, cols_in - 1)
            right = np.clip(np.rint(col_centre + offset).astype(int), 0, cols_in - 1)
            # Where the jaws land: both ends and the middle of each jaw face (rows across the jaws).
            # An unknown spot (a hole, a shadow) could be anything: it vetoes the grasp.
            jaws = np.full(mid.shape, -np.inf)
            for shift in (-face, 0.0, face):
                face_rows = np.clip(np.rint(row_centre + shift).astype(int), 0, rows_in - 1)
                spots = np.maximum(height[:, face_rows][:, :, left], height[:, face_rows][:, :, right])
                jaws = np.maximum(jaws, spots)
            contrast = np.nan_to_num(np.maximum(mid - jaws, 0.0), nan=0.0)
            rewards[:, m] = 1.0 - np.exp(-contrast / _CONTRAST)
        return rewards
