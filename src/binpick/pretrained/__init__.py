"""Trained models shipped with binpick, each a checkpoint folder with its run's config and curve.

All are the ``fast`` network (stride 2, receptive field 32 px, RGBD) trained in the simulator
(train objects) by the self-supervised loop, from scratch but for ``sim-lateral-v1``:

``sim-6dof-v8``
    6-DoF mode; the controller's fingertips 3 cm below the surface (``grasp_depth`` 0.03), the
    depth check (``min_grasp_depth`` 0.01), median slopes and certainty 0.  Made by
    ``binpick learn --out runs/6dof-v8 --config learn_config.json --attempts 18000 --workers 2``,
    then resumed to ``--attempts 27000``.
``sim-planar-v3``
    Planar mode, the paper's slopes: ``binpick learn --out runs/planar-v3 --config
    learn_config.json --attempts 27000 --workers 2``.
``sim-anycell-v1``
    6-DoF mode over randomized cells (bins, cameras, noise, grippers; six openings 2-10 cm), 50,000
    attempts: ``binpick learn --out runs/any-cell-v1 --config learn_config.json --workers 2``
    (``experiments/learn_any_cell.json``).  For cells other than the paper's; in the paper's own
    cell ``sim-6dof-v8`` picks more (CHANGELOG.md), so it stays the default.
``sim-lateral-v1``
    6-DoF mode with learned lateral angles (``--lateral learned``): rates six variants of the
    controller's (b, c) per planar pose; not from scratch: 30,000 attempts in the paper's cell
    continuing from ``sim-6dof-v8``'s weights:
    ``binpick learn --out runs/lateral-home-v1 --config learn_config.json --attempts 30000``
    (``experiments/learn_lateral_home.json``).

In each folder ``learn_config.json`` is the run's resolved configuration and ``curve.csv`` its
learning curve; the weights are those of the curve's last row; ``model.onnx`` and ``split.onnx``
are their exports (``binpick export``: the whole network, and the one split for rating only the
candidate cells, :mod:`binpick.model.sparse`).  Why each was chosen over its
predecessor (paired comparisons on development scenes) is in ``CHANGELOG.md`` and
``docs/experiments.md``; what they measure is in the README and ``results/REPORT.md``.
"""

from __future__ import annotations

from pathlib import Path

from ..errors import MissingFileError, ModelError

__all__ = ["SHIPPED", "DEFAULT_MODEL", "DEFAULT_FOR_KIND", "model_path", "model_folder"]

SHIPPED = ("sim-6dof-v8", "sim-planar-v3", "sim-anycell-v1", "sim-lateral-v1")
DEFAULT_MODEL = "sim-6dof-v8"
DEFAULT_FOR_KIND = {"6dof": "sim-6dof-v8", "planar": "sim-planar-v3"}
"""The shipped model trained in each controller mode (the benchmarks' defaults)."""


def model_path(name: str) -> Path:
    """Folder of a shipped model; raises ValueError for an unknown name."""
    if name not in SHIPPED:
        raise ModelError(f"no shipped model {name!r}; shipped: {list(SHIPPED)}")
    folder = Path(__file__).resolve().parent / name
    if not (folder / "model.json").is_file():
        raise MissingFileError(
            f"the shipped model {name!r} is missing from this installation ({folder}): reinstall binpick"
        )
    return folder


def model_folder(name_or_folder: str | Path) -> Path:
    """A shipped model's folder for its name (see :func:`model_path`), else the given checkpoint folder."""
    return model_path(name_or_folder) if name_or_folder in SHIPPED else Path(name_or_folder)
