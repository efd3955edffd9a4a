"""Test-wide setup: MuJoCo must render headless, and MUJOCO_GL is read when mujoco is imported."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")


def patience(seconds: float) -> float:
    """``seconds`` on an idle machine, stretched by how loaded this one is now (1 + the load average
    per core, at most 10 x): a test's deadline must hold on a newcomer's busy machine too."""
    load_per_core = os.getloadavg()[0] / (os.cpu_count() or 1)
    return seconds * min(10.0, 1.0 + load_per_core)
