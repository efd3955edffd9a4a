"""binpick's kernels: compiled by numba on first use, or run as NumPy / Python where compiling does not pay.

A kernel (:func:`kernel`) is a plain Python function that numba compiles unchanged.  Nothing is
imported or compiled until a kernel is first called; then either

- numba compiles it (``cache=True`` kernels load from numba's cache: cheap per kernel, but starting
  numba's typing and target machinery costs about 0.7 s of a cold process on two cores), or
- where numba cannot be imported, or within :func:`interpreted` while numba has not started in this
  process (a process that plans once: ``binpick plan``), its NumPy version runs (a vectorised
  equivalent given to :func:`kernel`), else the Python function itself.

A kernel that calls other kernels (by their module-level names) is compiled with its callees
compiled and bound in their place; interpreted, it calls their interpreted versions.

When numba starts, its NumPy support probes for a BLAS by importing ``scipy.linalg`` (a quarter of
a second; SciPy is in the full install for the simulator).  binpick's kernels use no BLAS, so
numba's NumPy support is loaded while ``scipy.linalg`` cannot be found, and SciPy imports as usual
afterwards (numba's ``np.dot`` and ``np.linalg`` still find it when they compile; only
``np.convolve`` / ``np.correlate`` inside jitted code take numba's own loop).  Where SciPy's linear
algebra is already imported (the simulator), nothing is changed.
"""

from __future__ import annotations

import importlib.abc
import sys
import types
from contextlib import contextmanager

__all__ = ["kernel", "interpreted", "available"]

_PROBED = ("scipy.linalg", "scipy.linalg.cython_blas")
_state = {"interpreting": 0, "numba": None, "tried": False}


@contextmanager
def interpreted():
    """Within, kernels run as NumPy / Python unless numba has already started in this process: for
    one plan, starting numba (about 0.7 s on two cores) costs more than its kernels save."""
    _state["interpreting"] += 1
    try:
        yield
    finally:
        _state["interpreting"] -= 1


def available() -> bool:
    """Whether numba can be imported (it is then started)."""
    return _numba() is not None


def kernel(function, numpy_version=None, **options) -> _Kernel:
    """``function`` as a kernel: compiled with ``numba.njit(**options)`` on first call, else
    ``numpy_version`` (same arguments, same results) or ``function`` itself (see the module docstring)."""
    return _Kernel(function, numpy_version, options)


class _Kernel:
    """A kernel: its numba dispatcher once made, else what :func:`interpreted` asks for (see :func:`kernel`)."""

    def __init__(self, function, numpy_version, options: dict):
        self.function, self.numpy_version, self.options = function, numpy_version, options
        self._dispatcher = None

    def __call__(self, *args):
        if self._dispatcher is not None:
            return self._dispatcher(*args)
        if (_state["interpreting"] and not _state["tried"]) or _numba() is None:
            return (self.numpy_version or self.function)(*args)
        return self.dispatcher()(*args)

    def dispatcher(self):
        """The numba dispatcher, with every kernel this one calls compiled and bound in its place."""
        if self._dispatcher is None:
            function, names = self.function, self.function.__code__.co_names
            callees = {n: k.dispatcher() for n in names if isinstance(k := function.__globals__.get(n), _Kernel)}
            if callees:
                rebound = types.FunctionType(
                    function.__code__, {**function.__globals__, **callees}, function.__name__, function.__defaults__
                )
                rebound.__qualname__, rebound.__module__ = function.__qualname__, function.__module__
                function = rebound
            self._dispatcher = _numba().njit(**self.options)(function)
        return self._dispatcher


class _WithoutScipyLinalg(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name in _PROBED:
            raise ModuleNotFoundError(f"{name} is not probed while numba starts (binpick.jit)", name=name)
        return None


def _numba():
    """numba, started without its SciPy probe (None where it cannot be imported)."""
    if not _state["tried"]:
        _state["tried"] = True
        _state["numba"] = _started()
    return _state["numba"]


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
