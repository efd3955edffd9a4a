"""The MuJoCo bin-picking world (extra ``sim``): it stands in for the paper's real cell.

Importing this package sets ``MUJOCO_GL=egl`` unless it is already set, because MuJoCo reads it
once, when it is first imported: headless machines render with EGL (or OSMesa); the ray-cast camera
backend needs no OpenGL at all.  This package never imports torch.
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
