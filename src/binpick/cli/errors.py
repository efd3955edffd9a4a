"""Which exceptions are the user's to fix, and how the command line says so in one line.

A :class:`binpick.errors.BinpickError` is always the user's.  An ``OSError`` is the user's when it
is about a path they gave (missing, unreadable, unwritable, a folder where a file was expected, a
full disk): it is reported with what to check.  Everything else is a bug and keeps its traceback.
"""

from __future__ import annotations

import errno
import sys

from ..errors import BinpickError

__all__ = ["user_error_message", "report_user_error", "USAGE_EXIT_CODE"]

USAGE_EXIT_CODE = 2

_OS_HINTS = {
    errno.ENOENT: "check the path",
    errno.EACCES: "check its permissions, or choose a path you can read and write",
    errno.EPERM: "check its permissions, or choose a path you can read and write",
    errno.EROFS: "the file system is read-only: choose another output folder",
    errno.ENOSPC: "the disk is full: free some space or choose another output folder",
    errno.EDQUOT: "the disk quota is used up: free some space or choose another output folder",
    errno.EISDIR: "a folder is in the way: give a file name",
    errno.ENOTDIR: "a file is in the way: give a folder (or remove the file)",
    errno.EEXIST: "something is in the way: remove it or choose another path",
    errno.ENAMETOOLONG: "the name is too long: choose a shorter path",
}
"""The OS errors that a path given by the user causes, and what to do about each."""


def user_error_message(error: BaseException) -> str | None:
    """The one-line message for an error the user can fix, or None for a bug."""
    if isinstance(error, BinpickError):
        return _one_line(str(error) or type(error).__name__)
    if isinstance(error, OSError) and error.errno in _OS_HINTS:
        where = error.filename if error.filename is not None else ""
        reason = error.strerror or str(error)
        text = f"{where}: {reason}" if where else reason
        return _one_line(f"{text} ({_OS_HINTS[error.errno]})")
    return None


def report_user_error(command: str, message: str) -> int:
    """Print ``binpick COMMAND: error: MESSAGE`` on stderr; returns the exit code 2."""
    print(f"binpick {command}: error: {message}", file=sys.stderr)
    return USAGE_EXIT_CODE


def _one_line(text: str) -> str:
    return " ".join(part.strip() for part in str(text).splitlines() if part.strip())
