"""One writer per run folder: an exclusive lock held while ``binpick learn`` runs.

The lock is an ``flock`` on the run folder itself (``RUN/.lock`` holds the holder's pid, for the
message only): deleting ``.lock`` cannot let a second writer in, and the operating system releases
the lock when the process ends, however it ends, so a killed run never leaves a stale lock, and a
second ``binpick learn`` on the same folder is refused at once instead of interleaving its attempts
with the first's.  While holding it, checkpoint folders that a killed
retraining left half written (``checkpoints/.partial-*``) are removed: nobody else can be writing them.
"""

from __future__ import annotations

import fcntl
import os
import shutil
from contextlib import contextmanager
from pathlib import Path

from ..errors import UsageError

__all__ = ["run_lock", "LOCK_FILE"]

LOCK_FILE = ".lock"


@contextmanager
def run_lock(folder: Path, log=print):
    """Hold the run folder's lock for the ``with`` block; a ``UsageError`` when another process holds it."""
    folder = Path(folder)
    directory = os.open(folder, os.O_RDONLY | os.O_DIRECTORY)
    try:
        fcntl.flock(directory, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        os.close(directory)
        raise UsageError(
            f"{folder}: another binpick learn is running on this run (pid {_holder(folder)}); wait for it, "
            "stop it, or choose another --out"
        ) from None
    try:
        (folder / LOCK_FILE).write_text(f"{os.getpid()}\n")
        _remove_partial_checkpoints(folder, log)
        yield
    finally:
        fcntl.flock(directory, fcntl.LOCK_UN)
        os.close(directory)


def _holder(folder: Path) -> str:
    try:
        return (folder / LOCK_FILE).read_text().strip() or "?"
    except OSError:
        return "?"


def _remove_partial_checkpoints(folder: Path, log) -> None:
    partial = sorted((folder / "checkpoints").glob(".partial-*"))
    for path in partial:
        shutil.rmtree(path, ignore_errors=True)
    if partial:
        log(f"removed {len(partial)} unfinished checkpoint folder(s) of an interrupted retraining")
