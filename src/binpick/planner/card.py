"""What a planner reads from a model's card: the controller it was trained with, its openings, its reward channels."""

from __future__ import annotations

import dataclasses
import warnings
from dataclasses import dataclass

import numpy as np

from ..gripper import Gripper
from ..lateral import LateralConfig
from ..model.checkpoint import CheckpointMismatch

__all__ = ["RewardChannels", "card_controller", "warn_if_other_controller", "with_model_widths"]


def _trained_controller(card) -> LateralConfig | None:
    """The controller settings the model was trained with, if its card says."""
    trained = card.provenance.get("controller") if isinstance(card.provenance, dict) else None
    if not trained:
        return None
    from .. import config as config_io

    return config_io.from_dict(LateralConfig, trained, "the model card's provenance.controller")


def card_controller(card) -> LateralConfig | None:
    """The controller settings a model plans with by default: those it was trained with, changed
    by its card's ``provenance["planning_controller"]`` (fields chosen after training, on
    development scenes; the card's ``planning_controller_note`` says why) where present."""
    trained = _trained_controller(card)
    changes = card.provenance.get("planning_controller") if isinstance(card.provenance, dict) else None
    if not changes:
        return trained
    from .. import config as config_io

    return config_io.replaced(trained or LateralConfig(), changes, "the model card's provenance.planning_controller")


def warn_if_other_controller(card, lateral: LateralConfig) -> None:
    """Warn when the model was trained with other controller settings than those it plans with.

    The controller is part of the primitive (paper Sec. III-C): the network learned the reward of
    grasps adapted by the settings in its card's ``provenance["controller"]``.  Cards without it
    (models trained by hand) are not checked.
    """
    trained = _trained_controller(card)
    if trained is None or trained == lateral:
        return
    differing = [
        f.name for f in dataclasses.fields(LateralConfig) if getattr(trained, f.name) != getattr(lateral, f.name)
    ]
    warnings.warn(
        "the model was trained with other controller settings: "
        + ", ".join(f"{k} {getattr(trained, k)} (trained) vs {getattr(lateral, k)} (now)" for k in differing),
        stacklevel=3,
    )


def with_model_widths(gripper: Gripper, card) -> Gripper:
    """``gripper`` pre-shaped to the model's openings that its stroke allows (a prefix of the card's
    sorted ``primitive_widths``); CheckpointMismatch when it can open none."""
    widths = gripper.openable(card.primitive_widths)
    if not widths:
        raise CheckpointMismatch(
            f"the gripper opens at most {100 * gripper.max_stroke:.1f} cm, narrower than every opening the model "
            f"rates ({', '.join(f'{100 * w:.1f}' for w in card.primitive_widths)} cm)"
        )
    return gripper.with_widths(widths)


@dataclass(frozen=True)
class RewardChannels:
    """The network outputs a planner rates: each a (primitive, lateral variant) pair.

    ``model`` (P,) int: the channel in the model's reward output; ``primitive`` (P,) int: its
    primitive m; ``variant`` (P,): its :class:`~binpick.lateral.LateralVariant`, None for the
    model-based controller.  A model's reward channels are primitive-major (m * V + v).
    """

    model: np.ndarray
    primitive: np.ndarray
    variant: tuple

    @staticmethod
    def of(card, primitives: int, policy: str) -> "RewardChannels":
        """The channels of the first ``primitives`` openings of ``card``'s model under ``policy``."""
        count = card.variant_count
        if policy == "learned" and not card.lateral_variants:
            raise CheckpointMismatch(
                "the model rates no lateral variants (it was trained with the model-based controller): "
                "plan with --lateral model-based"
            )
        variants = range(count) if policy == "learned" else range(1)
        pairs = [(m, v) for m in range(primitives) for v in variants]
        return RewardChannels(
            np.array([m * count + v for m, v in pairs], dtype=np.int64),
            np.array([m for m, _ in pairs], dtype=np.int64),
            tuple(card.lateral_variants[v] if v else None for _, v in pairs),
        )

    def variant_name(self, channel: int) -> str:
        variant = self.variant[channel]
        return "model" if variant is None else variant.name
