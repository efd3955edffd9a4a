"""The adaptation curve of issue 32 item 5, from the paired rows in ``results/compare/adapt-tray/``.

Run:  python experiments/adapt_curve.py [--folder results/compare/adapt-tray]

Each ``held-out-20-of-30-NNNNNN.json`` is ``binpick compare adapted:model=CHECKPOINT
start:model=sim-anycell-v1 --scenario held-out-20-of-30 --episodes 12 --first-seed 7570000``
(docs/experiments.md, "Adapting in a held-out cell"): the scenes of odd seeds are the tray the run
adapted in, those of even seeds the tote it never saw.  Prints per checkpoint and cell the
successes of both models on the same scenes, the attempts where only one succeeded, and the
two-sided sign test; then the held-out scanned objects' rows (``held-out-5-of-20-ycb-*.json``).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from binpick.stats import sign_test


def paired(rows: list[dict]) -> tuple[int, int, int, int, int]:
    """(scenes, adapted's successes, start's, only adapted, only start) over rows with both outcomes."""
    both = [row for row in rows if row.get("adapted") is not None and row.get("start") is not None]
    only_adapted = sum(row["adapted"] > row["start"] for row in both)
    only_start = sum(row["start"] > row["adapted"] for row in both)
    return len(both), sum(r["adapted"] for r in both), sum(r["start"] for r in both), only_adapted, only_start


def line(name: str, rows: list[dict]) -> str:
    scenes, ours, theirs, plus, minus = paired(rows)
    ours_text, theirs_text = (f"{k}/{scenes} ({100 * k / max(scenes, 1):.1f} %)" for k in (ours, theirs))
    return f"| {name} | {ours_text} | {theirs_text} | +{plus} / -{minus} | {sign_test(plus, minus):.3f} |"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--folder", default="results/compare/adapt-tray")
    folder = Path(parser.parse_args().folder)
    print("| checkpoint, cell | adapted | start (sim-anycell-v1) | only adapted / only start | p |")
    print("|---|---|---|---|---|")
    for path in sorted(folder.glob("held-out-20-of-30-*.json")):
        rows = json.loads(path.read_text())["rows"]
        name = path.stem.rsplit("-", 1)[1]
        print(line(f"{name}, tray (adapted in)", [r for r in rows if r["seed"] % 2 == 1]))
        print(line(f"{name}, tote (never seen)", [r for r in rows if r["seed"] % 2 == 0]))
    for path in sorted(folder.glob("held-out-5-of-20-ycb-*.json")):
        rows = json.loads(path.read_text())["rows"]
        name = path.stem.rsplit("-", 1)[1]
        print(line(f"{name}, scanned objects, tray", [r for r in rows if r["seed"] % 2 == 1]))
        print(line(f"{name}, scanned objects, tote", [r for r in rows if r["seed"] % 2 == 0]))


if __name__ == "__main__":
    main()
