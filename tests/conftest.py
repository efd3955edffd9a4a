"""Test-wide setup: MuJoCo must render headless, and MUJOCO_GL is read when mujoco is imported."""

import json
import os

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")


def patience(seconds: float) -> float:
    """``seconds`` on an idle machine, stretched by how loaded this one is now (1 + the load average
    per core, at most 10 x): a test's deadline must hold on a newcomer's busy machine too."""
    load_per_core = os.getloadavg()[0] / (os.cpu_count() or 1)
    return seconds * min(10.0, 1.0 + load_per_core)


@pytest.fixture(scope="module")
def frame_files(tmp_path_factory):
    """A synthetic bin on disk as ``binpick plan`` reads it (depth.png in mm, color.png,
    intrinsics.json, pose.json, bin.json)."""
    import cv2
    import numpy as np

    from binpick import config
    from binpick.camera import Camera, D435_640x480, look_at
    from binpick.synthetic import SyntheticScene

    folder = tmp_path_factory.mktemp("frame")
    scene = SyntheticScene.random(np.random.default_rng(5), 8)
    camera = Camera(D435_640x480, look_at((0.0, -0.1, 0.5), (0.0, 0.0, 0.0)))
    frame = scene.render(camera)
    cv2.imwrite(str(folder / "depth.png"), np.nan_to_num(frame.depth * 1000.0, nan=0.0).round().astype(np.uint16))
    cv2.imwrite(str(folder / "color.png"), cv2.cvtColor(frame.color, cv2.COLOR_RGB2BGR))
    config.save(camera.intrinsics, folder / "intrinsics.json")
    (folder / "pose.json").write_text(json.dumps({"T_world_cam": camera.T_world_cam.tolist()}))
    config.save(scene.bin, folder / "bin.json")
    return folder
