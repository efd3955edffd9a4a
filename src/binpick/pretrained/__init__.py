"""Trained models shipped with binpick, each a checkpoint folder with its run's config and curve.

Both are the ``fast`` network (stride 2, receptive field 32 px, RGBD) trained from scratch in the
simulator (train objects, normal fingers) by the self-supervised loop:

``sim-6dof-v8``
    6-DoF mode, 27,000 attempts, in the simulator with real closing speed and Coulomb friction,
    the controller's fingertips 3 cm below the surface (``grasp_depth`` 0.03; the default is 2 cm),
    the depth check (``min_grasp_depth`` 0.01), and median slopes without the lean towards the
    jaw-side faces (``slope_statistic`` median, ``certainty`` 0; the paper's reading is the
    default): ``binpick learn --out runs/6dof-v8 --config learn_config.json --attempts 18000
    --workers 2`` (seed 2; 52 minutes on 2 CPU cores, beside other work), then ``binpick learn
    --out runs/6dof-v8 --attempts 27000 --workers 2`` (resumed; 26 minutes).  At 18,000 attempts
    it was chosen over ``sim-6dof-v7`` (the same configuration with the paper's slopes, seed 1, in
    the git history) on development scenes, grasp by grasp (``benchmarks/paired_grasps.py``, both
    planning with median slopes): 276 against 260 of 309; at 27,000 over its own 18,000-attempt
    weights: 266 against 260 of 294.  The planner uses the controller settings in the card's
    ``provenance.controller`` unless given its own.
``sim-planar-v3``
    Planar mode, 27,000 attempts, the configuration of ``sim-planar-v2`` (that of ``sim-6dof-v7``:
    the paper's slopes, but ``mode`` planar and seed 0) trained from scratch to 27,000 attempts as
    ``sim-6dof-v8`` was: ``binpick learn --out runs/planar-v3 --config learn_config.json --attempts
    27000 --workers 2`` (72 minutes on 2 CPU cores, beside benchmarks).  Chosen over ``sim-planar-v2``
    (18,000 attempts, in the git history) by the rule fixed before looking, more grasps on fresh
    development scenes, grasp by grasp (planar 20 of 30, 12 episodes from 7,450,000, v2 driving):
    250 against 240 of 280 (+28 / -18).  (``sim-planar-v1``, trained in the earlier simulator, is in
    the git history.)

In each folder ``learn_config.json`` is the run's resolved configuration and ``curve.csv`` its
learning curve; the weights are those of the curve's last row.  Measured: see the README and
``results/REPORT.md``.
"""

from __future__ import annotations

from pathlib import Path

from ..errors import ModelError

__all__ = ["SHIPPED", "DEFAULT_MODEL", "DEFAULT_FOR_KIND", "model_path", "model_folder"]

SHIPPED = ("sim-6dof-v8", "sim-planar-v3")
DEFAULT_MODEL = "sim-6dof-v8"
DEFAULT_FOR_KIND = {"6dof": "sim-6dof-v8", "planar": "sim-planar-v3"}
"""The shipped model trained in each controller mode (the benchmarks' defaults)."""


def model_path(name: str) -> Path:
    """Folder of a shipped model; raises ValueError for an unknown name."""
    if name not in SHIPPED:
        raise ModelError(f"no shipped model {name!r}; shipped: {list(SHIPPED)}")
    folder = Path(__file__).resolve().parent / name
    if not (folder / "model.json").is_file():
        raise ModelError(f"the shipped model {name!r} is missing from this installation ({folder}): reinstall binpick")
    return folder


def model_folder(name_or_folder: str | Path) -> Path:
    """A shipped model's folder for its name (see :func:`model_path`), else the given checkpoint folder."""
    return model_path(name_or_folder) if name_or_folder in SHIPPED else Path(name_or_folder)
