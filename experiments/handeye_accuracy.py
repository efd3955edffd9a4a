"""Hand-eye accuracy against the number of photos: MuJoCo renders a ChArUco board on a flange at
random tilts (pixel noise 3 grey levels, blur 0.7 px), ``binpick.handeye`` recovers the fixed camera.

    MUJOCO_GL=egl python experiments/handeye_accuracy.py --trials 10 --out results/handeye_accuracy.json

Prints, for each photo count, the median and worst camera position [mm] and orientation [deg] error
over the trials (each trial its own poses and noise; photos that show too little of the board are
left out, as ``binpick calibrate`` does).
"""

from __future__ import annotations

import argparse
import json
import math

import numpy as np

from binpick.errors import FrameError
from binpick.geometry import invert_transform, make_transform, rot_x, rot_y, rot_z
from binpick.handeye import find_board, solve_hand_eye
from binpick.info import provenance
from binpick.sim.board_photos import BoardPhotos


def random_flange_pose(rng: np.random.Generator, tilt: float = 0.4) -> np.ndarray:
    turn = rot_z(rng.uniform(-0.6, 0.6)) @ rot_x(rng.uniform(-tilt, tilt)) @ rot_y(rng.uniform(-tilt, tilt))
    return make_transform(turn, (0.5 + rng.uniform(-0.08, 0.08), rng.uniform(-0.08, 0.08), 0.3))


def trial(scene: BoardPhotos, count: int, seed: int) -> tuple[float, float]:
    """(mm, deg) error of the camera recovered from ``count`` photos that show the board."""
    rng = np.random.default_rng(seed)
    flange, boards = [], []
    while len(flange) < count:
        T = random_flange_pose(rng)
        try:
            boards.append(find_board(scene.photo(T, rng), scene.intrinsics, scene.board).T_cam_board)
            flange.append(T)
        except FrameError:
            continue
    difference = invert_transform(scene.T_base_cam) @ solve_hand_eye(flange, boards).T
    angle = math.degrees(math.acos(min(1.0, (np.trace(difference[:3, :3]) - 1.0) / 2.0)))
    return 1e3 * float(np.linalg.norm(difference[:3, 3])), angle


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--counts", default="4,6,10,15,20")
    parser.add_argument("--trials", type=int, default=10)
    parser.add_argument("--out")
    args = parser.parse_args()
    scene = BoardPhotos()
    rows = []
    for count in (int(c) for c in args.counts.split(",")):
        errors = np.array([trial(scene, count, 1000 * count + t) for t in range(args.trials)])
        row = {
            "photos": count,
            "median_mm": float(np.median(errors[:, 0])),
            "max_mm": float(errors[:, 0].max()),
            "median_deg": float(np.median(errors[:, 1])),
            "max_deg": float(errors[:, 1].max()),
        }
        rows.append(row)
        print(
            f"{count:3d} photos: {row['median_mm']:.2f} mm (worst {row['max_mm']:.2f}), "
            f"{row['median_deg']:.3f} deg (worst {row['max_deg']:.3f}) over {args.trials} trials",
            flush=True,
        )
    scene.close()
    if args.out:
        with open(args.out, "w") as handle:
            json.dump({"rows": rows, "trials": args.trials, "provenance": provenance()}, handle, indent=2)


if __name__ == "__main__":
    main()
