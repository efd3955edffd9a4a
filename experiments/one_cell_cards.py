"""Write the one cell that ``sim-6dof-v8`` and ``sim-planar-v3`` were trained in into their cards.

Both were trained in the simulator's home cell only (``short_fingers`` false in their
``learn_config.json``); their cards recorded no ranges, so the planner checked nothing against
them.  This records that cell (:func:`binpick.cell.ranges.one_cell_ranges`: the home gripper and
bin, the camera's distance, tilt and pixel size on the floor) as ``provenance["cells"]``; the
weights and their card binding are untouched.  Run from the repository root:
``python experiments/one_cell_cards.py``.
"""

from __future__ import annotations

import json
from pathlib import Path

from binpick.cell.ranges import one_cell_ranges
from binpick.sim.scene import SimConfig

PRETRAINED = Path(__file__).resolve().parents[1] / "src" / "binpick" / "pretrained"


def home_cell_ranges() -> dict:
    home = SimConfig()
    pixel_size = home.camera_distance / home.intrinsics.fx  # [m] on the floor, straight below the camera
    return one_cell_ranges(home.gripper, home.bin, home.camera_distance, home.camera_tilt, pixel_size)


def main() -> None:
    for name in ("sim-6dof-v8", "sim-planar-v3"):
        path = PRETRAINED / name / "model.json"
        card = json.loads(path.read_text())
        card["provenance"]["cells"] = home_cell_ranges()
        path.write_text(json.dumps(card, indent=2) + "\n")
        print(f"{path}: cells = the home cell ({len(card['provenance']['cells'])} fields)")


if __name__ == "__main__":
    main()
