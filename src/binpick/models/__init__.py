"""Trained models shipped with binpick, each a checkpoint folder with its run's config and curve.

``sim-6dof-v2``: the ``fast`` network (stride 2, receptive field 32 px, RGBD) trained from scratch
in the simulator (6-DoF mode, train objects, normal fingers) by ``binpick learn --out runs/6dof-v2
--attempts 3000`` (13.4 min on 2 CPU cores), resumed with ``--attempts 9000`` (about 60 min more,
partly sharing the cores with other work); these are the weights after 9,000 attempts.
``learn_config.json`` is the run's resolved configuration and ``curve.csv`` its learning curve.
Measured: see the README.
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["SHIPPED", "DEFAULT_MODEL", "DEFAULT_FOR_KIND", "model_path"]

SHIPPED = ("sim-6dof-v2", "sim-planar-v1")
DEFAULT_MODEL = "sim-6dof-v2"
DEFAULT_FOR_KIND = {"6dof": "sim-6dof-v2", "planar": "sim-planar-v1"}
"""The shipped model trained in each controller mode (the benchmarks' defaults)."""


def model_path(name: str) -> Path:
    """Folder of a shipped model; raises ValueError for an unknown name."""
    if name not in SHIPPED:
        raise ValueError(f"no shipped model {name!r}; shipped: {list(SHIPPED)}")
    folder = Path(__file__).resolve().parent / name
    if not (folder / "model.json").is_file():
        raise FileNotFoundError(f"the shipped model {name!r} is missing from this installation ({folder})")
    return folder
