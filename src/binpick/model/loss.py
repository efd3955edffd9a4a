"""Training losses (paper IV-A, IV-E).

The network is trained on windows s' (B, C, w, w) -> outputs (B, channels, 1, 1).  Only the
executed primitive's reward channel has a label, so the binary cross-entropy is taken on that
channel alone.  Primitives are balanced by class weights normalised by their mean reward: with
p_m the mean reward of primitive m in the data, a success of primitive m weighs 0.5 / p_m and a
failure 0.5 / (1 - p_m) (so each primitive contributes equally whatever its success rate).  The
auxiliary heads regress the controller's (b, c) and the final gripper width with mean squared
error, on the executed primitive's channels too.
"""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F

__all__ = ["class_weights", "grasp_loss"]


def class_weights(primitives: np.ndarray, rewards: np.ndarray, count: int, floor: float = 0.02) -> np.ndarray:
    """(count, 2) float32 weights [failure, success] per primitive from the data's mean rewards.

    ``floor`` keeps a primitive that never (or always) succeeded from getting an infinite weight.
    """
    weights = np.ones((count, 2), dtype=np.float32)
    for m in range(count):
        chosen = primitives == m
        if chosen.any():
            mean = float(np.clip(rewards[chosen].mean(), floor, 1.0 - floor))
            weights[m] = (0.5 / (1.0 - mean), 0.5 / mean)
    return weights


def grasp_loss(
    outputs: torch.Tensor,
    primitive: torch.Tensor,
    reward: torch.Tensor,
    primitives: int,
    weights: torch.Tensor | None = None,
    lateral: torch.Tensor | None = None,
    width: torch.Tensor | None = None,
    aux_weight: float = 1.0,
) -> tuple[torch.Tensor, dict]:
    """Loss of a batch of windows.

    Parameters
    ----------
    outputs
        (B, channels, 1, 1) or (B, channels) raw network outputs.
    primitive
        (B,) int64 executed primitive.
    reward
        (B,) float 0/1 reward.
    weights
        (primitives, 2) class weights from :func:`class_weights`, or None for unweighted.
    lateral, width
        Optional targets (B, 2) [rad] and (B,) [m] for the auxiliary heads (present in the
        network's outputs after the reward channels: 2 M lateral, then M widths).

    Returns
    -------
    (total loss, {"bce": ..., "lateral_mse": ..., "width_mse": ...}) with floats in the dictionary.
    """
    flat = outputs.reshape(outputs.shape[0], -1)
    rows = torch.arange(flat.shape[0], device=flat.device)
    logits = flat[rows, primitive]
    target = reward.float()
    sample_weight = None
    if weights is not None:
        sample_weight = weights[primitive, target.long()]
    bce = F.binary_cross_entropy_with_logits(logits, target, weight=sample_weight)
    parts = {"bce": float(bce.detach())}
    total = bce
    column = primitives
    if lateral is not None:
        b = flat[rows, column + 2 * primitive]
        c = flat[rows, column + 2 * primitive + 1]
        mse = F.mse_loss(torch.stack([b, c], dim=1), lateral.float())
        total = total + aux_weight * mse
        parts["lateral_mse"] = float(mse.detach())
        column += 2 * primitives
    if width is not None:
        predicted = flat[rows, column + primitive]
        mse = F.mse_loss(predicted, width.float() * 10.0)  # in decimetres: the same scale as the angles
        total = total + aux_weight * mse
        parts["width_mse"] = float(mse.detach())
    return total, parts
