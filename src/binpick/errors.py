"""The errors a user can cause, under one base class.

Every error that bad input can cause (a file that is missing, empty or corrupt, a value out of
range, a model that does not fit the gripper) is a :class:`BinpickError`.  The command line reports
it in one line, naming the file or value and what to check, and exits with code 2; every other
exception is a bug and keeps its traceback (exit code 1).

The subclasses also derive from the built-in exception that the same failure raised before they
existed (``ValueError``, ``RuntimeError``), so that ``except ValueError`` in users' code still
catches them.
"""

from __future__ import annotations

__all__ = [
    "BinpickError",
    "UsageError",
    "MissingFileError",
    "ConfigError",
    "FrameError",
    "DepthUnitError",
    "SetupRefused",
    "ModelError",
    "CheckpointMismatch",
    "StoreError",
    "MeshError",
    "ServiceError",
]


class BinpickError(Exception):
    """Bad input from the user: reported in one line (exit code 2 on the command line)."""


class UsageError(BinpickError):
    """A command-line option or combination of options that cannot work (a missing extra, an unknown name)."""


class MissingFileError(BinpickError, FileNotFoundError):
    """An input file or folder the user named does not exist (still a ``FileNotFoundError``)."""


class ConfigError(BinpickError, ValueError):
    """A configuration file or dictionary does not match its dataclass (unknown key, wrong type, bad value)."""


class FrameError(BinpickError, ValueError):
    """An RGBD frame, intrinsics or pose file that cannot be read or does not fit together."""


class DepthUnitError(FrameError):
    """A depth unit that is neither a known name nor a positive number of metres per count."""


class SetupRefused(FrameError):
    """A fitted bin too doubtful to write (``binpick setup``): the figure that failed and the option to pass."""


class ModelError(BinpickError, ValueError):
    """A model folder or file that is missing, corrupt, or does not fit its card."""


class CheckpointMismatch(ModelError):
    """A model card that does not fit the planner's gripper, image resolution or network."""


class StoreError(BinpickError, RuntimeError):
    """An attempt store that cannot be opened, is corrupt, or does not match the run."""


class MeshError(BinpickError, ValueError):
    """A user's mesh file (or its JSON beside it) that cannot be used as a simulated object."""


class ServiceError(BinpickError):
    """The planning service refused a request (its one-line reason) or could not be reached."""

    def __init__(self, message: str, status: int | None = None):
        super().__init__(message)
        self.status = status
        """The HTTP status the service answered (None: not reached, or refused before sending)."""
