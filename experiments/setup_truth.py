"""``binpick setup`` against truth: randomized simulated cells whose bin is known, fitted, judged.

Run:  python experiments/setup_truth.py [--cells 200] [--first-seed 9100000] [--json out.json]

Each cell is drawn (:func:`binpick.sim.randomize.draw_cell`) from ranges wider than training's:
bins 0.15-0.70 m a side with walls 2-25 cm high or none (a table, a quarter of the cells), walls 5
mm-3 cm thick, cameras 0.4-1.2 m away (further where the bin needs it) tilted up to 0.5 rad, any of
the sensors with their noise, 0-30 objects dropped in.  One frame is fitted
(:func:`binpick.workspace.fit.fit_workspace`, as ``binpick setup`` does) and judged against the truth:

``right``    a table found as a table or a bin as a bin, the floor's normal within 1 deg, the inner
             floor's centre within 1 cm, each inner side within 1 cm, the yaw within 1 deg (modulo
             the bin's symmetry; a table's extent is what the camera sees of it, so only its plane is
             judged), the wall height within 1 cm;
``refused``  the fit was refused (:class:`binpick.errors.SetupRefused`: a doubt of
             :mod:`binpick.workspace.quality`; or no floor was found);
``wrong``    anything else: a wrong fit that would have been written;
``... (warned)``  right or wrong, written with a warning (:func:`binpick.workspace.quality.cautions`).

Each row also says what the fit was before the doubts were asked (``fitted``: right or wrong), so
that refusals of right fits show too.

Seeds from 9,100,000 are this script's own (neither benchmark, development nor training scenes).
"""

from __future__ import annotations

import argparse
import json
import math
import os
from collections import Counter

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402

from binpick.cell.ranges import CellRanges  # noqa: E402
from binpick.errors import FrameError  # noqa: E402
from binpick.geometry import invert_transform  # noqa: E402
from binpick.sim.randomize import draw_cell  # noqa: E402
from binpick.sim.world import SimCell  # noqa: E402
from binpick.workspace.fit import fit_workspace  # noqa: E402
from binpick.workspace.quality import cautions, doubts  # noqa: E402

TRUTH_RANGES = CellRanges(
    bin_side=(0.15, 0.70),
    table_fraction=0.25,
    wall_height=(0.02, 0.25),
    wall_thickness=(0.005, 0.03),
    camera_tilt=(0.0, 0.5),
    home_fraction=0.0,
)
"""Bins and walls wider than any training's (the fit must be right or refuse on cells no model
saw); cameras as training's, moved back until they see the whole bin, tilted a little more."""


def judge(fit, config, T_world_cam: np.ndarray) -> tuple[str, dict]:
    """('right' or 'wrong', the errors: centre [m], sides [m], yaw [deg], normal [deg], wall [m])."""
    truth = config.placed_bin()
    T_bin_cam = invert_transform(truth.T_world_bin) @ T_world_cam
    T_bin_fit = T_bin_cam @ invert_transform(fit.T_world_cam)  # the fitted bin frame in the true one
    normal = math.degrees(math.acos(float(np.clip(T_bin_fit[2, 2], -1.0, 1.0))))
    table = truth.wall_height <= 0
    errors = {"normal_deg": normal, "table": table, "fitted_walls": bool(fit.walls)}
    errors |= {"fitted_size": list(fit.bin.inner_size), "fitted_wall": fit.bin.wall_height}
    if table:
        return ("right" if not fit.walls and normal <= 1.0 else "wrong"), errors
    sides_true, sides_fit = sorted(truth.inner_size), sorted(fit.bin.inner_size)
    symmetry = math.pi / 2 if abs(sides_true[0] - sides_true[1]) < 0.01 else math.pi
    yaw = math.atan2(T_bin_fit[1, 0], T_bin_fit[0, 0])
    if truth.inner_size[0] < truth.inner_size[1]:
        yaw -= math.pi / 2  # the fit puts x along the longer side
    yaw = abs((yaw + symmetry / 2) % symmetry - symmetry / 2)
    errors |= {
        "centre_m": float(np.linalg.norm(T_bin_fit[:2, 3])),
        "sides_m": [float(abs(a - b)) for a, b in zip(sides_true, sides_fit)],
        "yaw_deg": math.degrees(yaw),
        "wall_m": float(abs(truth.wall_height - fit.bin.wall_height)),
    }
    right = (
        fit.walls
        and normal <= 1.0
        and errors["centre_m"] <= 0.01
        and max(errors["sides_m"]) <= 0.01
        and errors["yaw_deg"] <= 1.0
        and errors["wall_m"] <= 0.01
    )
    return ("right" if right else "wrong"), errors


def one_cell(seed: int) -> dict:
    rng = np.random.default_rng([seed, 17])
    config = draw_cell(TRUTH_RANGES, rng)
    cell = SimCell(config, "train", int(rng.integers(0, 31)), seed=seed)
    try:
        frame = cell.observe()
        row = {"seed": seed, "bin": list(config.bin.inner_size), "wall_height": config.bin.wall_height}
        row |= {"camera_tilt": config.camera_tilt, "camera_distance": config.camera_distance}
        try:
            fit = fit_workspace(frame)
        except FrameError as error:  # no floor, or two of them
            return row | {"verdict": "refused", "reason": str(error)}
        verdict, errors = judge(fit, config, frame.camera.T_world_cam)
        found, warned = doubts(fit.quality, fit.walls), cautions(fit.quality, fit.walls)
        row |= {"fitted": verdict, **errors, "quality": fit.quality.to_dict(), "doubts": found, "warnings": warned}
        return row | {"verdict": "refused" if found else verdict + (" (warned)" if warned else "")}
    finally:
        cell.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cells", type=int, default=200)
    parser.add_argument("--first-seed", type=int, default=9_100_000)
    parser.add_argument("--json", help="write every cell's row to this file")
    args = parser.parse_args()
    rows = []
    for index in range(args.cells):
        rows.append(one_cell(args.first_seed + index))
        print(f"[{index + 1}/{args.cells}] seed {rows[-1]['seed']}: {rows[-1]['verdict']}", flush=True)
    counts = Counter(row["verdict"] for row in rows)
    tables = Counter(row["verdict"] for row in rows if row["wall_height"] <= 0)
    right_refused = sum(row["verdict"] == "refused" and row.get("fitted") == "right" for row in rows)
    summary = {"cells": len(rows), **counts, "tables": dict(tables), "right_fits_refused": right_refused}
    print(json.dumps(summary))
    if args.json:
        with open(args.json, "w") as out:
            json.dump({"summary": summary, "rows": rows}, out, indent=1, default=float)


if __name__ == "__main__":
    main()
