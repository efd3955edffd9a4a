"""``binpick setup`` on public real RGBD frames others recorded: right, refused or wrong, per frame.

Run:  python experiments/real_suite.py --gqcnn PATH [--out runs/real-suite]

``PATH`` is a clone (or bare mirror) of https://github.com/BerkeleyAutomation/gqcnn: its example
frames are read from it with ``git show`` at fixed commits, never committed here (their licence,
the Regents of the University of California's, allows research and not-for-profit use with its
notice; see that repository's LICENSE).  Seventeen frames from four sensors, as the repository
ships them (depth in metres as (H, W, 1) arrays, intrinsics as autolab ``.intr`` files):

- ``phoxi-dexnet-{0..4}``, ``phoxi-fcgqcnn-{0..4}``: a Photoneo PhoXi above a bin of objects, 516 x 386;
- ``primesense-{0..4}``: a PrimeSense Carmine above a bin, 640 x 480;
- ``ensenso``: an Ensenso above one object, 680 x 480;
- ``kinect2``: a Kinect v2's depth (infrared camera) above a table scene, 512 x 424.

Each is fitted by ``binpick setup`` (in-process, the real CLI); the picture, ``setup.json`` and the
outcome go to ``OUT/NAME/``.  ``experiments/real_suite_judged.json`` holds what a person saw in each
fit's picture (right or wrong, and why), judged once by eye, refused fits included (so that a
refusal of a right fit shows), with the inner size of the fit judged (those of commit b91e8a9,
which gives the fits the verdicts were made on; two looked at again on 2926e4d's, as they say).
Frames it does not list, and fits whose inner sides moved more than 1 cm from the judged ones (a
changed fit: look at its picture again), are ``unjudged``.  ``OUT/suite.json`` and the printed
table give per frame: refused (and the line, and whether the fit was right), right or wrong.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import subprocess
from pathlib import Path

HEAD = "499a609fe9dfb074bdfb6c4e6e33667ea50f4c21"
ENSENSO = "9447e4e664a13e53611fdbf26b9bb8de3dfbb3ad"
KINECT = "9b480155e674949950d595f83ae272796b9892be"
JUDGED = Path(__file__).with_name("real_suite_judged.json")
SAME_FIT = 0.01
"""[m] a written fit whose inner sides lie within this of the judged fit's is the fit that was judged."""


def frames() -> dict[str, dict]:
    """name -> {commit, depth, intrinsics, color (or None)} paths in the gqcnn repository."""
    found = {}
    for kind, folder in (("dexnet", "dex-net_4.0"), ("fcgqcnn", "fcgqcnn")):
        for i in range(5):
            stem = f"data/examples/clutter/phoxi/{folder}/"
            found[f"phoxi-{kind}-{i}"] = {
                "commit": HEAD, "depth": stem + f"depth_{i}.npy", "color": stem + f"color_{i}.png",
                "intrinsics": "data/calib/phoxi/phoxi.intr",
            }  # fmt: skip
    for i in range(5):
        found[f"primesense-{i}"] = {
            "commit": HEAD, "depth": f"data/examples/clutter/primesense/depth_{i}.npy",
            "color": f"data/examples/clutter/primesense/color_{i}.png",
            "intrinsics": "data/calib/primesense/primesense.intr",
        }  # fmt: skip
    found["ensenso"] = {
        "commit": ENSENSO, "depth": "data/examples/single_object/enshape/depth.npy",
        "color": None, "intrinsics": "data/examples/single_object/enshape/enshape.intr",
    }  # fmt: skip
    found["kinect2"] = {
        "commit": KINECT, "depth": "data/examples/images/depth_0.npy",
        "color": None, "intrinsics": "data/examples/images/kinect2_overhead_ir.intr",
    }  # fmt: skip
    return found


def export(repository: Path, name: str, frame: dict, folder: Path) -> list[str]:
    """Write the frame's files into ``folder``; returns the frame options of ``binpick setup``."""
    folder.mkdir(parents=True, exist_ok=True)
    options = []
    for key, option in (("depth", "--depth"), ("color", "--color"), ("intrinsics", "--intrinsics")):
        if frame[key] is None:
            continue
        target = folder / Path(frame[key]).name
        data = subprocess.run(
            ["git", "-C", str(repository), "show", f"{frame['commit']}:{frame[key]}"], capture_output=True, check=True
        ).stdout
        target.write_bytes(data)
        options += [option, str(target)]
    return options + ["--depth-unit", "m"]


def fitted(options: list[str], out: Path) -> dict:
    """``binpick setup``'s outcome: written (its JSON) or refused (exit 2 and its line)."""
    from binpick.cli import main

    stdout, stderr = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
        code = main(["setup", *options, "--out", str(out), "--json"])
    if code == 0:
        payload = json.loads(stdout.getvalue())
        return {"outcome": "written", "inner_size": payload["inner_size"], "walls": payload["walls"],
                "wall_height": payload["wall_height"], "quality": payload["quality"],
                "warnings": payload["warnings"]}  # fmt: skip
    return {"outcome": "refused", "line": stderr.getvalue().strip().splitlines()[-1]}


def judged_verdict(row: dict, seen: dict) -> str:
    """The stored verdict of a written fit, or ``unjudged`` where none is stored or the fit is not
    the one judged (its inner sides moved more than :data:`SAME_FIT`)."""
    if "verdict" not in seen:
        return "unjudged"
    if "inner_size" in seen:
        moved = max(abs(a - b) for a, b in zip(sorted(row["inner_size"]), sorted(seen["inner_size"])))
        if moved > SAME_FIT:
            return "unjudged"
    return seen["verdict"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--gqcnn", required=True, type=Path, help="a clone or mirror of BerkeleyAutomation/gqcnn")
    parser.add_argument("--out", type=Path, default=Path("runs/real-suite"))
    args = parser.parse_args()
    judged = json.loads(JUDGED.read_text()) if JUDGED.is_file() else {}
    rows = {}
    for name, frame in frames().items():
        row = fitted(export(args.gqcnn, name, frame, args.out / "frames" / name), args.out / name)
        seen = judged.get(name, {})
        verdict = "refused" if row["outcome"] == "refused" else judged_verdict(row, seen)
        verdict += " (warned)" if row.get("warnings") else ""
        rows[name] = {**row, "verdict": verdict, "fit_was": seen.get("verdict"), "judged": seen.get("why")}
        print(f"{name:20s} {verdict:9s} {row.get('line') or row['inner_size']}", flush=True)
    kinds = ("right", "right (warned)", "refused", "wrong", "wrong (warned)", "unjudged")
    counts = {v: sum(r["verdict"] == v for r in rows.values()) for v in kinds}
    counts["right_fits_refused"] = sum(r["verdict"] == "refused" and r["fit_was"] == "right" for r in rows.values())
    print(json.dumps(counts))
    (args.out / "suite.json").write_text(json.dumps({"summary": counts, "frames": rows}, indent=1) + "\n")


if __name__ == "__main__":
    main()
