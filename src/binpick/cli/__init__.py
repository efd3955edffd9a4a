"""The ``binpick`` command line.

Every subcommand prints a human-readable summary, or with ``--json`` one JSON object on stdout
(progress goes to stderr then), so scripts can rely on it.  Exit codes: 0 success, 2 bad input
(one line on stderr naming the file or value and what to check, no traceback), 1 an unexpected
failure (with its traceback: a bug to report).

Each subcommand lives in its own module beside its parser (``register(subparsers)`` adds it);
choices are taken from the module that owns them.  See ``binpick SUBCOMMAND --help``.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from .. import __version__
from .errors import report_user_error, user_error_message

__all__ = ["main", "build_parser", "COMMANDS"]

COMMANDS = {
    "info": "info",
    "demo": "info",
    "setup": "setup",
    "calibrate": "calibrate",
    "ortho": "frames",
    "plan": "frames",
    "serve": "serve",
    "timing": "timing",
    "learn": "learn",
    "train": "learn",
    "validate": "learn",
    "export": "learn",
    "bench": "bench",
    "compare": "bench",
    "report": "bench",
    "sim": "sim",
}
"""Subcommand -> the module of this package that registers it (in the order ``--help`` lists them).
Only the module of the command being run is imported: a plan does not pay for the simulator's options."""


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The parser of every subcommand, or (``command``) of the module that registers that one."""
    parser = argparse.ArgumentParser(
        prog="binpick", description="Learned 6-DoF bin picking with model-based adaptive primitives."
    )
    parser.add_argument("--version", action="version", version=f"binpick {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    modules = [COMMANDS[command]] if command in COMMANDS else list(dict.fromkeys(COMMANDS.values()))
    for name in modules:
        importlib.import_module(f"{__name__}.{name}").register(subparsers)
    return parser


_WRITES_RESULTS = ("bench", "compare", "timing", "learn", "train", "distill", "export")
"""Commands whose results record the commit they ran (:func:`binpick.info.provenance`)."""


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(argv[0] if argv else None)
    args = parser.parse_args(argv)
    if not getattr(args, "handler", None):
        parser.print_help()
        return 0
    if args.command in _WRITES_RESULTS:
        from ..info import provenance

        provenance()  # the code as it is now, before a long run (cached: results name this commit)
    try:
        return args.handler(args)
    except KeyboardInterrupt:
        print(f"binpick {args.command}: interrupted; what was committed is kept", file=sys.stderr)
        return 130
    except Exception as error:  # user errors become one line; everything else is re-raised
        message = user_error_message(error)
        if message is None:
            raise
        return report_user_error(args.command, message)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
