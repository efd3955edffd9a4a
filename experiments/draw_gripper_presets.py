"""Draw every gripper preset's collision model to scale: ``docs/gripper_presets.png``.

Each column is one preset: above, the section along the jaws (x-z, angle c) opened to its widest
primitive among the any-cell openings; below, the section across the jaws (y-z, angle b).  The
rectangles are exactly what the lateral controller tests for collisions.

    python experiments/draw_gripper_presets.py [--out docs/gripper_presets.png]
"""

from __future__ import annotations

import argparse

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.patches import Rectangle  # noqa: E402

from binpick.gripper import ANY_GRIPPER_WIDTHS, SectionModel  # noqa: E402
from binpick.gripper.presets import GRIPPER_PRESETS  # noqa: E402


def draw_section(axes, section: SectionModel, title: str) -> None:
    """The two finger rectangles and the palm of ``section`` [cm], TCP at the origin."""
    cm = 100.0
    inner, outer = section.enclosed_half_width * cm, section.finger_half_width * cm
    fingers = [(inner, outer - inner), (-outer, outer - inner)] if inner > 0 else [(-outer, 2 * outer)]
    for left, width in fingers:
        axes.add_patch(Rectangle((left, 0), width, section.finger_length * cm, color="tab:blue"))
    palm_height = (section.considered_height - section.finger_length) * cm
    palm = Rectangle(
        (-section.palm_half_width * cm, section.finger_length * cm),
        2 * section.palm_half_width * cm,
        palm_height,
        color="tab:gray",
    )
    axes.add_patch(palm)
    axes.plot(0, 0, "r+", markersize=10)
    axes.set_title(title, fontsize=8)
    axes.set_aspect("equal")
    axes.set_xlim(-12, 12)
    axes.set_ylim(-1, 23)
    axes.tick_params(labelsize=7)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="docs/gripper_presets.png")
    args = parser.parse_args()
    figure, grid = plt.subplots(2, len(GRIPPER_PRESETS), figsize=(2.2 * len(GRIPPER_PRESETS), 5.2))
    for column, (name, gripper) in enumerate(GRIPPER_PRESETS.items()):
        opened = gripper.with_widths(gripper.openable(ANY_GRIPPER_WIDTHS))
        widest = opened.primitive_count - 1
        draw_section(
            grid[0, column], opened.section_c(widest), f"{name}\nx-z, open {100 * opened.width(widest):.1f} cm"
        )
        draw_section(grid[1, column], gripper.section_b(), "y-z (across the jaws)")
    grid[0, 0].set_ylabel("z above the TCP [cm]", fontsize=8)
    grid[1, 0].set_ylabel("z above the TCP [cm]", fontsize=8)
    figure.suptitle("Gripper presets: the controller's collision model to scale (red +: TCP)", fontsize=10)
    figure.tight_layout()
    figure.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
