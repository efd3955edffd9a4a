"""Test-wide setup: MuJoCo must render headless, and MUJOCO_GL is read when mujoco is imported."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
