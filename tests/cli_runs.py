"""Running the real CLI in-process from tests: its JSON, and the setup -> plan sequence of a new cell."""

import contextlib
import io
import json
from pathlib import Path

from binpick import config
from binpick.cli import main
from binpick.workspace import Bin


def run_json(argv: list) -> dict:
    """``binpick ARGV --json``'s one JSON object (the command must succeed)."""
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert main([str(part) for part in argv] + ["--json"]) == 0
    return json.loads(out.getvalue())


def setup_then_plan(frame_options: list, folder: Path, *plan_options, setup_options=()) -> tuple[Bin, dict]:
    """``binpick setup`` (with ``setup_options``) into ``folder``, then ``binpick plan`` with the files
    it wrote: (the fitted bin, the plan)."""
    run_json(["setup", *frame_options, *setup_options, "--out", folder])
    plan = run_json(
        ["plan", *frame_options, "--pose", folder / "pose.json", "--bin", folder / "bin.json", *plan_options]
    )
    return config.load(Bin, folder / "bin.json"), plan
