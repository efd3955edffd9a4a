"""Orthographic images as network input (NumPy only, shared by torch and ONNX Runtime backends).

Channel 0 is the height, mapped so that unknown cells are 0 (as in the authors' images, where 0
means "no depth") and the bin floor is clearly above that: (h + ``height_offset``) /
``height_scale``, clipped to [0, 1].  Channels 1-3, when used, are RGB / 255 (0 where unknown).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError, FrameError

__all__ = ["InputConfig", "network_input"]


@dataclass(frozen=True)
class InputConfig:
    """How heights and colours become network input."""

    channels: int = 4
    """4: height + RGB; 1: height only."""
    height_offset: float = 0.02
    """[m] added before scaling, so that the floor (h = 0) maps to offset / scale, not to "unknown"."""
    height_scale: float = 0.2
    """[m] of height (plus offset) that map to 1."""

    def __post_init__(self) -> None:
        if self.channels not in (1, 4):
            raise ConfigError(f"input channels must be 1 (depth) or 4 (RGBD), got {self.channels}")
        if not self.height_scale > 0:
            raise ConfigError("height_scale must be positive")


def network_input(height: np.ndarray, color: np.ndarray | None, config: InputConfig) -> np.ndarray:
    """(H, W, C) float32 network input from heights (H, W) [m, NaN unknown] and RGB (H, W, 3) uint8."""
    height = np.asarray(height)
    known = np.isfinite(height)
    out = np.zeros(height.shape + (config.channels,), dtype=np.float32)
    out[..., 0] = np.where(
        known, np.clip((np.nan_to_num(height) + config.height_offset) / config.height_scale, 0.0, 1.0), 0.0
    )
    if config.channels == 4:
        if color is None:
            raise FrameError("this network needs colour (4 input channels), but the frame has none")
        out[..., 1:] = np.where(known[..., None], np.asarray(color, dtype=np.float32) / 255.0, 0.0)
    return out
