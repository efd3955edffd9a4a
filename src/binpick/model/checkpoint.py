"""Checkpoints: weights in safetensors (no pickle, nothing runs on load) and a JSON model card.

A checkpoint is a folder::

    model.json          ModelCard: architecture, inputs, image settings, primitives, provenance
    weights.safetensors the network's state dict
    model.onnx          optional, from binpick.model.export (for ONNX Runtime, without torch)

The planner takes the pixel size, window and rotations from the card, and plans with the card's
openings that the gripper's stroke allows (a gripper that opens none is refused).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
from dataclasses import dataclass, field
from pathlib import Path

from .. import config as config_io
from ..errors import CheckpointMismatch, ConfigError, MissingFileError, ModelError
from ..lateral.config import LateralVariant
from .architecture import NetworkConfig
from .inputs import InputConfig

__all__ = [
    "ModelCard",
    "CheckpointMismatch",
    "save_checkpoint",
    "load_checkpoint",
    "read_card",
    "file_sha256",
    "record_file_digests",
    "check_file_digest",
]

CARD_FILE = "model.json"
WEIGHTS_FILE = "weights.safetensors"
ONNX_FILE = "model.onnx"
SPLIT_ONNX_FILE = "split.onnx"
"""psi split for rating only the candidate cells (:mod:`binpick.model.sparse`); optional."""
SPLIT_INT8_FILE = "split.int8.onnx"
"""The split network with 8-bit weights and activations (:mod:`binpick.model.quantize`); optional,
run by the ``auto`` backend where present (``onnx`` runs ``split.onnx``)."""


@dataclass(frozen=True)
class ModelCard:
    """Everything needed to use a trained network correctly, and where it came from."""

    network: NetworkConfig
    inputs: InputConfig = field(default_factory=InputConfig)
    pixels_per_metre: float = 320.0
    window_size: int = 32
    rotations: int = 20
    primitive_widths: tuple[float, ...] = (0.025, 0.04, 0.055, 0.07)
    trained_for: str = "6dof"
    """The controller mode the training data was collected with: ``6dof`` or ``planar``."""
    provenance: dict = field(default_factory=dict, compare=False)
    """Free-form: the command, data set, attempts, seeds, date that produced the weights."""
    lateral_variants: tuple[LateralVariant, ...] = ()
    """The lateral choices a learned-lateral model rates (:data:`binpick.lateral.LEARNED_VARIANTS`;
    the first is the model-based controller's); empty: one, the model-based controller.  The
    network's reward channels are (primitive, variant) pairs, primitive-major:
    ``network.primitives`` = len(``primitive_widths``) x max(1, len(``lateral_variants``))."""

    file_sha256: dict = field(default_factory=dict, compare=False)
    """SHA-256 (hex) of each file written with the card (``weights.safetensors``, ``model.onnx``,
    ``split.onnx``), checked when the file is loaded: a file edited, truncated or taken from another
    checkpoint is refused.  Empty in cards written before 0.4.0 (nothing is checked)."""

    @property
    def variant_count(self) -> int:
        """Lateral choices per primitive: 1 for a model-based-lateral model."""
        return max(1, len(self.lateral_variants))

    def __post_init__(self) -> None:
        if self.network.input_channels != self.inputs.channels:
            raise ConfigError(
                f"network has {self.network.input_channels} input channels, inputs say {self.inputs.channels}"
            )
        if self.network.primitives != len(self.primitive_widths) * self.variant_count:
            raise ConfigError(
                f"network has {self.network.primitives} reward channels, card lists {len(self.primitive_widths)} "
                f"widths x {self.variant_count} lateral variants"
            )
        if self.lateral_variants and self.lateral_variants[0].desired(0.3, -0.2) != (0.3, -0.2):
            raise ConfigError("a model's first lateral variant must be the model-based controller's (1, 0, 1, 0)")
        if self.trained_for not in ("6dof", "planar"):
            raise ConfigError(f"trained_for must be 6dof or planar, got {self.trained_for!r}")


def save_checkpoint(folder: str | os.PathLike, network, card: ModelCard) -> Path:
    """Write the weights and the card into ``folder`` (created); returns the folder."""
    from safetensors.torch import save_file

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    state = {k: v.detach().cpu().contiguous() for k, v in network.state_dict().items()}
    save_file(state, str(folder / WEIGHTS_FILE), metadata={CARD_BINDING: card_binding(card)})
    card = dataclasses.replace(card, file_sha256={WEIGHTS_FILE: file_sha256(folder / WEIGHTS_FILE)})
    config_io.save(_with_provenance(card), folder / CARD_FILE)
    return folder


def file_sha256(path: str | os.PathLike) -> str:
    """The SHA-256 of a file's bytes, as 64 hex digits."""
    digest = hashlib.sha256()
    with open(path, "rb") as file:
        for block in iter(lambda: file.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def record_file_digests(folder: str | os.PathLike, names: tuple[str, ...]) -> None:
    """Write the SHA-256 of ``folder/name`` for each name into the folder's card (others kept)."""
    path = Path(folder) / CARD_FILE
    card = json.loads(path.read_text())
    card["file_sha256"] = {**card.get("file_sha256", {}), **{n: file_sha256(Path(folder) / n) for n in names}}
    temporary = path.with_name(path.name + ".tmp")
    temporary.write_text(json.dumps(card, indent=2) + "\n")
    os.replace(temporary, path)


def check_file_digest(card: ModelCard, path: str | os.PathLike) -> None:
    """Raise ModelError when ``path``'s bytes are not those its card recorded (nothing recorded: no check)."""
    path = Path(path)
    expected = card.file_sha256.get(path.name)
    if expected is None:
        return
    found = file_sha256(path)
    if found != expected:
        raise ModelError(
            f"{path}: its SHA-256 {found[:12]}... is not the {expected[:12]}... in {CARD_FILE}: the file was "
            "changed, truncated or comes from another checkpoint; copy the checkpoint folder again"
        )


def _with_provenance(card: ModelCard) -> ModelCard:
    """``card`` with the code that wrote it (``provenance["binpick"]``: version, commit, dirty)."""
    from ..info import provenance

    if not isinstance(card.provenance, dict):
        return card
    return dataclasses.replace(card, provenance={**card.provenance, "binpick": provenance()})


CARD_BINDING = "binpick_card"
"""Metadata key, in the weights (safetensors) and in ``model.onnx``, of the card fields they were made for."""


def card_binding(card: ModelCard) -> str:
    """The card's fields that say how to read the network's inputs and outputs, as JSON: saved
    with the weights, so that an edited card (or weights copied into another folder) is caught."""
    fields = ("network", "inputs", "pixels_per_metre", "window_size", "primitive_widths")
    fields += ("lateral_variants",) if card.lateral_variants else ()  # older cards' bindings stay as they were
    return json.dumps({name: config_io.to_dict(getattr(card, name)) for name in fields}, sort_keys=True)


def check_binding(card: ModelCard, saved: str | None, where: str) -> None:
    """Raise ModelError when ``saved`` (the binding stored with weights, None for older files) does
    not describe ``card``."""
    if saved is None:
        return
    ours, theirs = json.loads(card_binding(card)), json.loads(saved)
    differing = sorted(name for name in ours if ours[name] != theirs.get(name))
    if differing:
        raise ModelError(
            f"{where} was made for another model card (it differs in {', '.join(differing)}): the card was "
            "edited or the files of two checkpoints were mixed; use the folder the weights came with"
        )


def read_card(folder: str | os.PathLike) -> ModelCard:
    path = Path(folder) / CARD_FILE
    if not path.is_file():
        raise MissingFileError(
            f"{path}: no such file; {Path(folder)} is not a binpick checkpoint folder "
            "(give a folder written by binpick learn or binpick train, or a shipped model's name)"
        )
    return config_io.load(ModelCard, path)


def load_checkpoint(folder: str | os.PathLike, device: str = "cpu"):
    """(GraspNetwork in eval mode, ModelCard) from a checkpoint folder."""
    from safetensors import SafetensorError, safe_open
    from safetensors.torch import load_file

    from .network import GraspNetwork

    card = read_card(folder)
    network = GraspNetwork(card.network)
    weights = Path(folder) / WEIGHTS_FILE
    if not weights.is_file():
        raise MissingFileError(f"{weights}: no such file (the checkpoint folder is incomplete)")
    check_file_digest(card, weights)
    try:
        state = load_file(str(weights), device=device)
        with safe_open(str(weights), framework="pt") as handle:
            check_binding(card, (handle.metadata() or {}).get(CARD_BINDING), str(weights))
    except (SafetensorError, OSError, ValueError) as error:
        if isinstance(error, ModelError):
            raise
        raise ModelError(f"{weights}: not readable safetensors weights ({error}); copy the checkpoint again") from None
    try:
        missing, unexpected = network.load_state_dict(state, strict=False)
    except RuntimeError as error:  # a tensor of another shape: the card's architecture was edited
        shapes = [line.strip() for line in str(error).splitlines() if "size mismatch" in line][:1]
        raise CheckpointMismatch(f"{weights}: weights do not fit the card's architecture ({shapes or error})") from None
    if missing or unexpected:
        raise CheckpointMismatch(
            f"{weights}: weights do not fit the card's architecture "
            f"(missing {sorted(missing)[:5]}, unexpected {sorted(unexpected)[:5]})"
        )
    return network.to(device).eval(), card


def card_summary(card: ModelCard) -> str:
    return json.dumps(config_io.to_dict(card), indent=2)
