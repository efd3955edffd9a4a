"""The parallel-jaw gripper: its geometry, collision model and primitives (:mod:`~binpick.gripper.gripper`),
and named presets of common grippers (:mod:`~binpick.gripper.presets`)."""

from .gripper import ANY_GRIPPER_WIDTHS, PAPER_WIDTHS, SHORT_FINGER_LENGTH, Gripper, SectionModel

__all__ = ["Gripper", "SectionModel", "SHORT_FINGER_LENGTH", "PAPER_WIDTHS", "ANY_GRIPPER_WIDTHS"]
