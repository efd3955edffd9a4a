"""A package's public names imported on first use (PEP 562 module ``__getattr__``).

Every ``binpick`` command imports the package and the CLI imports :mod:`binpick.lateral`'s
configuration; the modules behind their public names pull in numba and OpenCV (about 0.5 s), which
only planning needs.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable


def lazy_exports(package: str, exports: dict[str, str]) -> tuple[Callable[[str], object], Callable[[], list[str]]]:
    """``(__getattr__, __dir__)`` for ``package`` (its ``__name__``): each name in ``exports``
    (public name -> the submodule that defines it, relative to the package) is imported when first
    looked up and then kept in the package, so later lookups are plain attribute reads."""

    def __getattr__(name: str) -> object:
        if name not in exports:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(f".{exports[name]}", package), name)
        setattr(sys.modules[package], name, value)
        return value

    def __dir__() -> list[str]:
        return sorted(set(vars(sys.modules[package])) | set(exports))

    return __getattr__, __dir__
