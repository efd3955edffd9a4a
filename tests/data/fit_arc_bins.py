"""Fit the ARC tote's floor for each real camera and write ``arc_camera{0,1}_bin.json``.

Run from the repository root:  python tests/data/fit_arc_bins.py  (needs ../shared/realdata).

The two ARC cameras' world calibrations disagree about the floor (about 9 cm in height and 4 deg
in tilt), so each camera gets its own bin: a RANSAC plane fit to the empty tote
(``background-N``), refined by least squares, then the inner footprint from the largest connected
patch of floor cells in an orthographic image on that plane.  Wall height: the 90th percentile of
the heights of the cells just outside that patch (about 0.12 m and 0.10 m).  The inner size is the
floor patch shrunk by 1 cm on each side, to stay off the tapered walls.
"""

import json
from pathlib import Path

import cv2
import numpy as np

from binpick.frame import load_frame
from binpick.geometry import make_transform
from binpick.ortho import OrthoSpec, plane_pose_from_points, render_depth

REALDATA = Path(__file__).resolve().parents[2] / ".." / "shared" / "realdata" / "arc"
OUT = Path(__file__).resolve().parent


def fit_plane(points: np.ndarray, rng: np.random.Generator, tolerance: float = 0.005):
    best_count, best = 0, None
    for _ in range(300):
        sample = points[rng.choice(len(points), 3, replace=False)]
        normal = np.cross(sample[1] - sample[0], sample[2] - sample[0])
        if np.linalg.norm(normal) < 1e-9:
            continue
        normal /= np.linalg.norm(normal)
        if abs(normal[2]) < 0.9:  # the floor is roughly horizontal in the world
            continue
        count = int((np.abs((points - sample[0]) @ normal) < tolerance).sum())
        if count > best_count:
            best_count, best = count, (sample[0], normal)
    origin, normal = best
    inliers = points[np.abs((points - origin) @ normal) < tolerance]
    centroid = inliers.mean(axis=0)
    normal = np.linalg.svd(inliers - centroid, full_matrices=False)[2][2]
    return centroid, normal * np.sign(normal[2])


def main() -> None:
    rng = np.random.default_rng(0)
    for camera in (0, 1):
        stem = "parallel-jaw-grasping_"
        frame = load_frame(
            REALDATA / f"{stem}background-{camera}.depth.png",
            REALDATA / f"{stem}camera-{camera}.intrinsics.txt",
            "0.1mm",
            pose_path=REALDATA / f"{stem}camera-{camera}.pose.txt",
        )
        points, _ = frame.camera.depth_to_points(frame.depth)
        centroid, normal = fit_plane(points.astype(float), rng)
        T_world_plane = plane_pose_from_points(centroid, normal)
        spec = OrthoSpec((0.9, 0.9), 200.0, (-0.05, 0.4), T_world_plane)
        image = render_depth(frame.depth, frame.camera, spec)
        floor = cv2.morphologyEx(
            (np.abs(image.height) < 0.015).astype(np.uint8), cv2.MORPH_CLOSE, np.ones((5, 5), np.uint8)
        )
        _, labels, stats, _ = cv2.connectedComponentsWithStats(floor)
        patch = labels == 1 + np.argmax(stats[1:, cv2.CC_STAT_AREA])
        x, y = spec.pixel_to_plane(*np.nonzero(patch))
        (x0, x1), (y0, y1) = np.percentile(x, [1, 99]), np.percentile(y, [1, 99])
        rim = cv2.dilate(patch.astype(np.uint8), np.ones((9, 9), np.uint8)).astype(bool) & ~patch
        wall_height = float(np.nanpercentile(image.height[rim], 90))
        T_world_bin = T_world_plane @ make_transform(np.eye(3), [(x0 + x1) / 2, (y0 + y1) / 2, 0.0])
        bin_json = {
            # 1 cm in from the floor patch's edge on every side: ARC totes have tapered walls.
            "inner_size": [round(float(x1 - x0) - 0.02, 4), round(float(y1 - y0) - 0.02, 4)],
            "wall_height": round(wall_height, 4),
            "wall_thickness": 0.01,
            "T_world_bin": np.round(T_world_bin, 6).tolist(),
        }
        path = OUT / f"arc_camera{camera}_bin.json"
        path.write_text(json.dumps(bin_json, indent=2) + "\n")
        print(f"{path}: inner {bin_json['inner_size']} m, walls {bin_json['wall_height']} m")


if __name__ == "__main__":
    main()
