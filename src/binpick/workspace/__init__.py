"""The bin: the :class:`Bin` model (:mod:`~binpick.workspace.bin`), fitting one to a camera frame
(:mod:`~binpick.workspace.fit`, ``binpick setup``) and saying why a frame misses it
(:mod:`~binpick.workspace.diagnose`)."""

from .bin import Bin

__all__ = ["Bin"]
