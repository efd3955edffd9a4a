"""numba for binpick's kernels, started without its SciPy probe.

The first time numba compiles or loads a cached kernel it imports its NumPy support, which probes
for a BLAS by importing ``scipy.linalg`` (a quarter of a second of a cold ``binpick plan`` on two
cores; SciPy is in the full install for the simulator).  binpick's kernels use no BLAS, so here
numba's NumPy support is loaded while ``scipy.linalg`` cannot be found, and SciPy imports as usual
afterwards: numba's ``np.dot`` and ``np.linalg`` still find it when they compile; only
``np.convolve`` / ``np.correlate`` inside jitted code take numba's own loop instead of BLAS.
Where SciPy's linear algebra is already imported (the simulator), nothing is changed.

``numba`` is the module, or None where it cannot be imported (the kernels' NumPy paths then run).
"""

from __future__ import annotations

import importlib.abc
import sys

__all__ = ["numba"]

_PROBED = ("scipy.linalg", "scipy.linalg.cython_blas")


class _WithoutScipyLinalg(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name in _PROBED:
            raise ModuleNotFoundError(f"{name} is not probed while numba starts (binpick.jit)", name=name)
        return None


def _started():
    try:
        import numba
    except ImportError:  # pragma: no cover - exercised only where numba is missing
        return None
    if "numba.np.arraymath" in sys.modules or "scipy.linalg" in sys.modules:
        return numba
    blocker = _WithoutScipyLinalg()
    sys.meta_path.insert(0, blocker)
    try:
        import numba.np.arraymath  # noqa: F401  (its BLAS probe runs now, and fails fast)
    finally:
        sys.meta_path.remove(blocker)
    return numba


numba = _started()
