"""Training psi on stored attempts (paper IV-A): Adam, augmentations, class weights, auxiliary heads.

The validation split is by scene (never by attempt), and the validation binary cross-entropy is
unweighted and without augmentation, so that it is comparable between retrainings and runs.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import torch
import torch.nn.functional as F

from ..errors import StoreError
from ..model.loss import class_weights, grasp_loss
from ..model.network import GraspNetwork, NetworkConfig
from .windows import Augmentation, WindowSet, augment, split_by_scene

__all__ = ["TrainConfig", "train_network", "validation_bce", "ranking_auc", "executed_rewards"]


@dataclass(frozen=True)
class TrainConfig:
    learning_rate: float = 1e-4
    """Adam's step size (paper: 1e-4)."""
    batch_size: int = 64
    steps: int = 300
    """Optimiser steps per (re)training."""
    max_epochs: float | None = None
    """At most this many passes over the training windows (fewer ``steps`` while there are few
    windows: a run that starts from a model otherwise fits its first few hundred attempts by heart
    and forgets what the model knew).  None: always ``steps``."""
    validation: float = 0.2
    """Share of scenes held out."""
    aux_weight: float = 0.5
    augmentation: Augmentation = field(default_factory=Augmentation)
    height_scale: float = 0.2
    seed: int = 0
    prior_weight: float = 0.0
    """Weight of a term that keeps the network's rewards close to a prior network's (learning
    without forgetting): the binary cross-entropy between the two networks' rewards on every
    training batch, over every reward channel, not only the executed one.  It keeps what the prior
    knew where the new attempts say nothing (a run started from a model, adapting to a new cell).
    0: none; needs the ``prior`` of :func:`train_network`."""


def ranking_auc(scores: np.ndarray, labels: np.ndarray) -> float:
    """Area under the ROC curve (how well scores rank successes above failures); NaN if one class is absent."""
    labels = np.asarray(labels) > 0.5
    positives, negatives = int(labels.sum()), int((~labels).sum())
    if positives == 0 or negatives == 0:
        return float("nan")
    order = np.argsort(scores, kind="stable")
    ranks = np.empty(len(scores))
    ranks[order] = np.arange(1, len(scores) + 1)
    return float((ranks[labels].sum() - positives * (positives + 1) / 2) / (positives * negatives))


def _executed_logits(network: GraspNetwork, windows: WindowSet, batch: int = 512) -> np.ndarray:
    """(N,) the network's logit for the executed primitive of each window (eval mode)."""
    network.eval()
    out = []
    with torch.inference_mode():
        for start in range(0, len(windows), batch):
            x = torch.from_numpy(windows.inputs[start : start + batch])
            logits = network(x).reshape(x.shape[0], -1)
            out.append(
                logits[torch.arange(x.shape[0]), torch.from_numpy(windows.primitive[start : start + batch])].numpy()
            )
    return np.concatenate(out) if out else np.zeros(0, dtype=np.float32)


def executed_rewards(network: GraspNetwork, windows: WindowSet) -> np.ndarray:
    """(N,) predicted probability of the executed primitive for each window."""
    return 1.0 / (1.0 + np.exp(-_executed_logits(network, windows)))


def validation_bce(network: GraspNetwork, windows: WindowSet) -> float:
    """Unweighted BCE of the executed primitive's reward over ``windows`` (NaN if empty)."""
    if len(windows) == 0:
        return float("nan")
    logits = torch.from_numpy(_executed_logits(network, windows))
    return float(F.binary_cross_entropy_with_logits(logits, torch.from_numpy(windows.reward)))


def _batch_loss(network, network_config, config: TrainConfig, train_set, index, weights, rng, prior):
    """The loss of one augmented batch ``index`` of ``train_set`` (and the prior's term, if any)."""
    x = torch.from_numpy(augment(train_set.inputs[index], rng, config.augmentation, config.height_scale))
    lateral = torch.from_numpy(train_set.lateral[index]) if network_config.aux_lateral else None
    width = torch.from_numpy(train_set.width[index]) if network_config.aux_width else None
    outputs = network(x)
    primitives = network_config.primitives
    loss, _ = grasp_loss(
        outputs,
        torch.from_numpy(train_set.primitive[index]),
        torch.from_numpy(train_set.reward[index]),
        primitives,
        weights,
        lateral,
        width,
        config.aux_weight,
    )
    if prior is not None:
        with torch.no_grad():
            remembered = torch.sigmoid(prior(x)[:, :primitives])
        loss = loss + config.prior_weight * F.binary_cross_entropy_with_logits(outputs[:, :primitives], remembered)
    return loss


def train_network(
    windows: WindowSet,
    network_config: NetworkConfig,
    config: TrainConfig,
    network: GraspNetwork | None = None,
    log=None,
    prior: GraspNetwork | None = None,
) -> tuple[GraspNetwork, dict]:
    """Train (or continue training) psi on ``windows``; returns the network and a report.

    ``prior``: the network whose rewards ``config.prior_weight`` keeps this one close to (frozen)."""
    torch.manual_seed(config.seed)
    rng = np.random.default_rng(config.seed)
    network = network or GraspNetwork(network_config)
    train_index, validation_index = split_by_scene(windows.scene, config.validation)
    if train_index.size == 0:
        raise StoreError("no training windows (every scene fell into the validation split?)")
    train_set, validation_set = windows.subset(train_index), windows.subset(validation_index)
    primitives = network_config.primitives
    weights = torch.from_numpy(class_weights(train_set.primitive, train_set.reward, primitives))
    optimiser = torch.optim.Adam(network.parameters(), lr=config.learning_rate)
    started = time.perf_counter()
    network.train()
    losses = []
    batch = min(config.batch_size, len(train_set))
    prior = prior.eval() if prior is not None and config.prior_weight > 0 else None
    steps = config.steps
    if config.max_epochs is not None:
        steps = max(1, min(steps, int(config.max_epochs * len(train_set) / batch)))
    for _ in range(steps):
        index = rng.choice(len(train_set), batch, replace=len(train_set) < batch)
        loss = _batch_loss(network, network_config, config, train_set, index, weights, rng, prior)
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
        losses.append(loss.item())
    report = {
        "train_windows": int(len(train_set)),
        "validation_windows": int(len(validation_set)),
        "train_loss_last": float(np.mean(losses[-20:])) if losses else float("nan"),
        "validation_bce": validation_bce(network, validation_set),
        "validation_auc": ranking_auc(executed_rewards(network, validation_set), validation_set.reward),
        "seconds": time.perf_counter() - started,
        "steps": steps,
    }
    network.eval()
    if log:
        log(
            f"trained {steps} steps on {report['train_windows']} windows in {report['seconds']:.1f} s: "
            f"validation BCE {report['validation_bce']:.4f}, AUC {report['validation_auc']:.3f} "
            f"({report['validation_windows']} windows)"
        )
    return network, report
