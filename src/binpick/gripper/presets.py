"""Named grippers: the collision geometry of common parallel-jaw grippers as :class:`Gripper` fields.

Every number is in metres in the grasp frame of :mod:`binpick.gripper` and was measured from the
manufacturer's published geometry (the sources are in :data:`PRESET_SOURCES` and
``docs/gripper.md``).  Linkage grippers (Robotiq) move their links outwards as they open; the
presets take the extent at the widest opening, which keeps the collision model conservative.
"""

from __future__ import annotations

from ..errors import ConfigError
from .gripper import Gripper

__all__ = ["GRIPPER_PRESETS", "PRESET_SOURCES", "gripper_preset", "is_preset_name"]

GRIPPER_PRESETS: dict[str, Gripper] = {
    # The simulator's Franka-hand-like gripper of the paper (binpick's default).
    "default": Gripper(),
    # The paper's "short fingers" variant of the default.
    "short-fingers": Gripper().with_short_fingers(),
    # Franka Emika hand with its standard fingers: stroke 2 x 40 mm; the hand body as the collision
    # capsule of MuJoCo Menagerie's model (radius 40 mm, 120 mm long, along the jaws); fingers from
    # the tip pads' end 111.9 mm below the flange, 42 mm below the body's capsule (70 mm).
    "franka-hand": Gripper(
        finger_length=0.042,
        palm_height=0.07,
        palm_half_length=0.10,
        palm_half_depth=0.04,
        finger_width=0.022,
        finger_thickness=0.02,
        max_stroke=0.08,
    ),
    # Robotiq 2F-85: pads 22 mm wide, 37.5 mm long (Menagerie's pad boxes), their inner faces
    # 85.4 mm apart fully open, the fingertips 59 mm below the 90 mm housing (84.8 x 75 mm); the
    # four-bar links reach about 30 mm out behind the pads.
    "robotiq-2f-85": Gripper(
        finger_length=0.06,
        palm_height=0.09,
        palm_half_length=0.0424,
        palm_half_depth=0.0375,
        finger_width=0.022,
        finger_thickness=0.03,
        max_stroke=0.085,
    ),
    # Robotiq 2F-140 (experiments/measure_robotiq_2f140.py on Robotiq's ROS collision meshes): pad
    # faces 128.6 mm apart open (the datasheet's 140 mm is without the pads), fingertips 119.5 mm
    # below the housing, links 39 mm wide reaching 37 mm out behind the pads when open.
    "robotiq-2f-140": Gripper(
        finger_length=0.12,
        palm_height=0.09,
        palm_half_length=0.0424,
        palm_half_depth=0.0375,
        finger_width=0.039,
        finger_thickness=0.037,
        max_stroke=0.128,
    ),
}
"""Gripper presets by name, as ``--gripper NAME`` and the service's ``"gripper": "NAME"`` take them."""

PRESET_SOURCES: dict[str, str] = {
    "default": "binpick's simulated gripper (the paper's cell)",
    "short-fingers": "the default with 4 cm fingers (paper, Table I)",
    "franka-hand": "Franka Emika hand datasheet (80 mm stroke); MuJoCo Menagerie franka_emika_panda/mjx_hand.xml",
    "robotiq-2f-85": "Robotiq 2F-85 (85 mm stroke); MuJoCo Menagerie robotiq_2f85/2f85.xml; Robotiq's ROS base link",
    "robotiq-2f-140": "Robotiq's ROS description robotiq_2f_140_gripper_visualization (collision meshes, URDF)",
}


def is_preset_name(value: str) -> bool:
    """Whether ``value`` names a preset rather than a file (no path separator, no suffix)."""
    return "/" not in value and "\\" not in value and "." not in value


def gripper_preset(name: str) -> Gripper:
    """The preset gripper called ``name``; :class:`ConfigError` listing the presets otherwise."""
    try:
        return GRIPPER_PRESETS[name]
    except KeyError:
        raise ConfigError(
            f"unknown gripper preset {name!r}: use one of {', '.join(GRIPPER_PRESETS)} or a gripper JSON file"
        ) from None
