"""How every subcommand writes its result: text for people, one JSON object for scripts."""

from __future__ import annotations

import argparse
import json
import sys

__all__ = ["emit", "progress"]


def emit(args: argparse.Namespace, payload: dict, text: str) -> None:
    """Print ``payload`` as one JSON object (with ``--json``) or ``text``."""
    if getattr(args, "json", False):
        json.dump(payload, sys.stdout, indent=2, default=str)
        sys.stdout.write("\n")
    else:
        print(text)


def progress(args: argparse.Namespace):
    """A ``log(message)`` for progress lines: stderr under ``--json`` (stdout holds the JSON), else stdout."""
    stream = sys.stderr if getattr(args, "json", False) else sys.stdout
    return lambda message: print(message, file=stream, flush=True)
