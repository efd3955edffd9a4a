"""``binpick report``: the paper's tables and figures from measured results, side by side with the paper.

Everything is read from a results folder (small files, kept in the repository)::

    bench/SCENARIO.POLICY.json   binpick bench all --policy model random heuristic --out results/bench
    timing.json                  binpick timing --json > results/timing.json
    bullet/*.json                python experiments/bullet_clutter.py ... --json results/bullet/...
    arm_cycle_*.json             python experiments/arm_cycle.py ... --out results/arm_cycle_....json
    lateral.csv                  Fig. 6 data, from a run's store: binpick report --store runs/.../attempts.sqlite
    aux_tasks.csv                Fig. 7 data, from a run's store: binpick report --aux-store runs/.../attempts.sqlite

and the learning curves of the shipped models.  It writes ``REPORT.md`` and PNG plots into the same
folder.  A missing input leaves its section saying how to produce it, never an invented number.
matplotlib is required (``binpick[report]``): without it the command refuses instead of writing a
report without figures over one that has them.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np

from ..errors import UsageError
from .arm_report import section_arm, section_arm_physics
from .scenarios import SCENARIOS

__all__ = ["lateral_histogram", "write_lateral_csv", "write_report", "PAPER_TIMING_MS"]

PAPER_TIMING_MS = {"6dof": (15.3, 33.0, 48.3), "planar": (9.8, 32.8, 42.6)}
"""The paper's Table II for its method (processing, inference, overall [ms], GPU)."""

_ANGLE_EDGES = np.linspace(-0.6, 0.6, 25)  # [rad] 0.05 rad bins over the controller's range (max_lateral 0.5)


def lateral_histogram(b: np.ndarray, c: np.ndarray, reward: np.ndarray, edges: np.ndarray = _ANGLE_EDGES) -> list[dict]:
    """Fig. 6: per angle bin, how many attempts had that b (c) and their grasp success.

    ``b``, ``c``: (N,) float [rad] lateral angles of the executed grasps; ``reward``: (N,) 0/1.
    Angles outside ``edges`` are counted in the outermost bins.
    """
    b, c, reward = np.asarray(b, float), np.asarray(c, float), np.asarray(reward, float)
    rows = []
    clipped = {name: np.clip(values, edges[0], edges[-1] - 1e-9) for name, values in (("b", b), ("c", c))}
    for low, high in zip(edges[:-1], edges[1:]):
        row = {"angle_low": float(low), "angle_high": float(high)}
        for name, values in clipped.items():
            inside = (values >= low) & (values < high)
            row[f"count_{name}"] = int(inside.sum())
            row[f"success_{name}"] = float(reward[inside].mean()) if inside.any() else math.nan
        rows.append(row)
    return rows


def write_lateral_csv(store_path: str | Path, out: str | Path) -> Path:
    """Fig. 6 data from a 6-DoF run's attempt store (every attempt of the run)."""
    from ..data.store import AttemptStore

    with AttemptStore(store_path, readonly=True) as store:
        attempts = [a for a in store.attempts(with_crops=False) if a.mode == "6dof"]
    rows = lateral_histogram([a.b for a in attempts], [a.c for a in attempts], [a.reward for a in attempts])
    out = Path(out)
    with open(out, "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    return out


def _percent(rate, error=None) -> str:
    if rate is None or (isinstance(rate, float) and math.isnan(rate)):
        return "--"
    return f"{100 * rate:.1f} ± {100 * error:.1f} %" if error is not None else f"{100 * rate:.1f} %"


def _read_csv(path: Path) -> list[dict]:
    with open(path, newline="") as handle:
        return [{k: float(v) if _is_number(v) else v for k, v in row.items()} for row in csv.DictReader(handle)]


def _is_number(text: str) -> bool:
    try:
        float(text)
        return True
    except (TypeError, ValueError):
        return False


def _episodes_done(result: dict) -> str:
    """How many episodes reached their target n (the rest hit the attempt cap or ran out of grasps),
    and how many ended because the planner proposed nothing: their remaining objects count no
    attempts, so many of them flatter the grasp rate."""
    episodes = result["episodes"]
    done = sum(e["stopped_because"] == "target reached" for e in episodes)
    empty = sum(e["stopped_because"] == "no grasp proposed" for e in episodes)
    gone = sum(e["stopped_because"] == "bin empty" for e in episodes)
    notes = [f"{empty} without a grasp"] * bool(empty) + [f"{gone} lost the last object"] * bool(gone)
    return f"{done}/{len(episodes)}" + (f" ({', '.join(notes)})" if notes else "")


def _double_picks(result: dict | None) -> str:
    """The share of attempts that carried two or more objects ("not counted": measured before 0.4)."""
    if result is None:
        return "--"
    if "double_picks" not in result:
        return "not counted"
    return f"{100 * result['double_pick_rate']:.1f} % ({result['double_picks']})"


_OTHER_MODELS = {"anycell": ("bench-anycell", "any-cell model"), "lateral": ("bench-lateral", "learned lateral")}
"""Columns beside the default models': key -> (results folder, what the column shows)."""


def _table_one(results: dict) -> list[str]:
    """Table I rows; ``results`` maps (scenario, policy) to a bench result, a policy of
    :data:`_OTHER_MODELS` being another model's (from its folder): its column appears when there is one."""
    others = [key for key in _OTHER_MODELS if any(policy == key for _, policy in results)]
    extra = "".join(f" ours ({_OTHER_MODELS[key][1]}) | attempts |" for key in others)
    lines = [
        "| scenario | what | ours (model) | attempts | episodes done | double picks |"
        + extra
        + " random | heuristic | paper (real robot) |",
        "|---|---|---|---|---|---|" + "---|---|" * len(others) + "---|---|---|",
    ]
    for name, scenario in SCENARIOS.items():
        model = results.get((name, "model"))
        cells = [name, scenario.description]
        cells.append(_percent(model["grasp_rate"], model["standard_error"]) if model else "not run")
        cells.append(str(model["attempts"]) if model else "--")
        cells.append(_episodes_done(model) if model else "--")
        cells.append(_double_picks(model))
        for key in others:
            other = results.get((name, key))
            cells.append(_percent(other["grasp_rate"], other["standard_error"]) if other else "--")
            cells.append(str(other["attempts"]) if other else "--")
        for policy in ("random", "heuristic"):
            row = results.get((name, policy))
            cells.append(_percent(row["grasp_rate"], row["standard_error"]) if row else "--")
        paper = scenario.paper_rate
        cells.append(f"{100 * paper:.1f} % ({scenario.paper_attempts})" if paper is not None else "--")
        lines.append("| " + " | ".join(cells) + " |")
    protocol = [(n, p) for n in ("clutter", "held-out-clutter") for p in ("model", *others) if (n, p) in results]
    lines += [""] if protocol else []
    for name, policy in protocol:
        row = results[(name, policy)]
        lines.append(
            f"{name} protocol ({_OTHER_MODELS[policy][1] if policy in _OTHER_MODELS else 'model'}): grasp success "
            f"{_percent(row['grasp_rate'], row['standard_error'])}, declutter rate "
            f"{_percent(row['declutter_rate'])} over {row['episodes_run']} rounds."
        )
    return lines


def _table_two(timing: dict) -> list[str]:
    lines = [
        "| configuration | processing [ms] | inference [ms] | adaption [ms] | overall [ms] | paper overall [ms] |",
        "|---|---|---|---|---|---|",
    ]
    for key, row in timing["configurations"].items():
        mode = key.split("/")[-1]

        def cell(part, row=row):
            q1, q3 = row[part]["iqr"]
            return f"{row[part]['median']:.1f} ({q1:.1f}–{q3:.1f})"

        paper = PAPER_TIMING_MS.get(mode)
        lines.append(
            f"| {key} ({row['architecture']}, {row['rotations']} rotations, {row['backend']}"
            f"{', ' + row['split_file'] if row.get('split_file') else ''}) | "
            f"{cell('processing')} | {cell('inference')} | {cell('adaption')} | {cell('overall')} | "
            f"{paper[2] if paper else '--'} |"
        )
    return lines


def _plot_lateral(rows: list[dict], path: Path) -> None:
    import matplotlib.pyplot as plt

    centres = np.array([(r["angle_low"] + r["angle_high"]) / 2 for r in rows])
    width = rows[0]["angle_high"] - rows[0]["angle_low"]
    figure, (top, bottom) = plt.subplots(2, 1, figsize=(6, 5), sharex=True)
    for offset, name, colour in ((-width / 4, "b", "tab:red"), (width / 4, "c", "tab:blue")):
        top.bar(centres + offset, [r[f"count_{name}"] for r in rows], width / 2, color=colour, label=name)
        bottom.plot(centres, [100 * r[f"success_{name}"] for r in rows], "o-", color=colour, label=name)
    top.set_ylabel("attempts")
    top.set_yscale("log")
    top.legend()
    bottom.set_ylabel("grasp success [%]")
    bottom.set_xlabel("lateral angle [rad]")
    bottom.set_ylim(0, 100)
    figure.suptitle("Fig. 6: lateral angles over the training attempts")
    figure.tight_layout()
    figure.savefig(path, dpi=100)
    plt.close(figure)


def _plot_aux(rows: list[dict], path: Path) -> None:
    import matplotlib.pyplot as plt

    figure, axis = plt.subplots(figsize=(6, 3.5))
    for variant in sorted({r["variant"] for r in rows}):
        points = sorted((r["attempts"], r["validation_bce"]) for r in rows if r["variant"] == variant)
        axis.plot([p[0] for p in points], [p[1] for p in points], "o-", label=variant)
    axis.set_xscale("log")
    axis.set_xlabel("training attempts")
    axis.set_ylabel("validation BCE")
    axis.legend()
    axis.set_title("Fig. 7: auxiliary tasks")
    figure.tight_layout()
    figure.savefig(path, dpi=100)
    plt.close(figure)


def _plot_curves(curves: dict[str, list[dict]], path: Path) -> None:
    import matplotlib.pyplot as plt

    figure, (rate, bce) = plt.subplots(2, 1, figsize=(6, 5), sharex=True)
    for name, rows in curves.items():
        attempts = [r["attempts"] for r in rows]
        rate.plot(attempts, [100 * r["grasp_rate_since_last_model"] for r in rows], label=name)
        bce.plot(attempts, [r["validation_bce"] for r in rows], label=name)
    rate.set_ylabel("training grasp rate [%]")
    rate.legend()
    bce.set_ylabel("validation BCE")
    bce.set_xlabel("attempts")
    figure.suptitle("Learning curves of the shipped models")
    figure.tight_layout()
    figure.savefig(path, dpi=100)
    plt.close(figure)


def write_report(folder: str | Path, log=print) -> Path:
    """Write ``REPORT.md`` (and PNG plots where matplotlib is installed) into ``folder``.

    Without matplotlib the report would lose its figures, so it is refused (a ``UsageError``)
    rather than written over a report that has them.
    """
    import importlib.util

    folder = Path(folder)
    if importlib.util.find_spec("matplotlib") is None:
        raise UsageError("binpick report draws its figures with matplotlib: pip install 'binpick[report]'")
    import matplotlib

    matplotlib.use("Agg")
    lines = [
        "# binpick: the paper's experiments in simulation",
        "",
        "Generated by `binpick report` from the files in this folder; every number was measured by the "
        "command named in its section. The paper's figures are from a real robot (Table I) and a GPU "
        "(Table II); ours from the MuJoCo cell and this machine's CPU.",
        "",
    ]
    for section in (
        _section_table_one,
        _section_bullet,
        section_arm,
        section_arm_physics,
        _section_table_two,
        _section_fig6,
        _section_fig7,
        _section_curves,
    ):
        lines += section(folder)
    path = folder / "REPORT.md"
    path.write_text("\n".join(lines) + "\n")
    log(f"wrote {path}")
    return path


def _section_table_one(folder: Path) -> list[str]:
    results = {}
    for path in sorted((folder / "bench").glob("*.json")):
        result = json.loads(path.read_text())
        results[(result["scenario"], result["policy"])] = result
    for key, (subfolder, _) in _OTHER_MODELS.items():
        for path in sorted((folder / subfolder).glob("*.model.json")):
            result = json.loads(path.read_text())
            results[(result["scenario"], key)] = result
    lines = [
        "## Table I: grasp rate",
        "",
        "`bash experiments/table1.sh` (`binpick bench` row by row; the other columns' commands are in its "
        "header; benchmark seeds from 0; "
        "± is the binomial standard error; *episodes done*: episodes that reached their target of n picks "
        "before the attempt cap max(2n, n + 10) or running out of grasps, and how many ended because the "
        "planner proposed nothing or because the last object had left the bin (thrown out, counted as lost) "
        "— a few objects that are never picked fill the cap with failures and weigh heavily in the grasp "
        "rate of the 1-object rows).",
        "",
    ]
    lines += _table_one(results) if results else ["No results yet: run the command above."]
    models_used = sorted({r["model"] for (_, policy), r in results.items() if policy == "model"})
    if models_used:
        lines += ["", "Models: " + ", ".join(f"`{m}`" for m in models_used) + "."]
    # The physics is chaotic: another build of these packages moves single grasps, and rows by a few points.
    builds = sorted(
        {
            ", ".join(
                f"{name} {version}" for name, version in sorted(packages.items()) if version and name != "binpick"
            )
            for packages in (r.get("config", {}).get("packages") for r in results.values())
            if packages
        }
    )
    if builds:
        lines += ["", "Measured with " + "; ".join(builds) + "."]
    return lines + _releases(results)


def _releases(results: dict) -> list[str]:
    """A line naming the binpick release(s) each column was measured with: a release's defaults
    (what counts as a success, which checks run) move its rows, so a table may mix them."""
    columns: dict[str, set] = {}
    for (_, policy), result in results.items():
        release = result.get("config", {}).get("binpick", "unknown")
        columns.setdefault(_OTHER_MODELS[policy][1] if policy in _OTHER_MODELS else policy, set()).add(release)
    if not columns:
        return []
    named = [f"{column} {', '.join(sorted(releases))}" for column, releases in sorted(columns.items())]
    return ["", "binpick release per column: " + "; ".join(named) + "."]


def _section_bullet(folder: Path) -> list[str]:
    """The second simulator's rows (``results/bullet/*.json`` of ``experiments/bullet_clutter.py``)."""
    rows = [json.loads(path.read_text()) for path in sorted((folder / "bullet").glob("*.json"))]
    if not rows:
        return []
    lines = [
        "",
        "## A second simulator written by others: PyBullet clutter removal",
        "",
        "`python experiments/bullet_clutter.py --model M [--lateral learned] --scene pile|packed --rounds 20 "
        "--json results/bullet/MODEL-LATERAL-SCENE.json` (PyBullet's physics, renderer and held-out objects, "
        "VGN's protocol: a round ends after two failures in a row; ± the binomial standard error).",
        "",
        "| model | lateral | scene | grasp rate | declutter | double picks | attempts |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in sorted(rows, key=lambda r: (r["scene"], r["model"], r["lateral"])):
        lines.append(
            f"| `{r['model']}` | {r['lateral']} | {r['scene']} | {_percent(r['grasp_rate'], r['standard_error'])} | "
            f"{_percent(r['declutter_rate'])} | {r['double_picks']} | {r['attempts']} |"
        )
    return lines


def _section_table_two(folder: Path) -> list[str]:
    command = "`binpick timing --json [--depth F --intrinsics F --bin F] > results/timing.json` (your frame)"
    lines = ["", "## Table II: planning time", "", command, ""]
    timing_path = folder / "timing.json"
    if not timing_path.is_file():
        return lines + ["Not measured yet: run the command above."]
    timing = json.loads(timing_path.read_text())
    frames = timing.get("frames") or {"": timing.get("frame", "")}  # before 0.2.0: one frame
    described = "; ".join(f"{name}: {text}" if name else text for name, text in frames.items())
    cpu = timing.get("machine") or {}
    where = f", on {cpu['cpu']} ({cpu['cores']} cores)" if "cpu" in cpu else ""
    lines += [f"Median (interquartile range) over {timing['repeats']} plans of each frame ({described}){where}.", ""]
    return lines + _table_two(timing)


def _section_fig6(folder: Path) -> list[str]:
    lines = ["", "## Fig. 6: lateral angles during training", ""]
    lateral_path = folder / "lateral.csv"
    if not lateral_path.is_file():
        return lines + ["No data yet: `binpick report --store runs/6dof/attempts.sqlite`."]
    rows = _read_csv(lateral_path)
    total = max(sum(r["count_b"] for r in rows), 1)

    def share(angle: str, keep) -> float:
        return 100 * sum(r[f"count_{angle}"] for r in rows if keep(0.5 * (r["angle_low"] + r["angle_high"]))) / total

    lines.append(
        f"{int(total)} training attempts. Near planar (|angle| < 0.1 rad): "
        f"b {share('b', lambda m: abs(m) < 0.1):.0f} %, "
        f"c {share('c', lambda m: abs(m) < 0.1):.0f} %; at the controller's limit (|angle| > 0.45 rad): "
        f"b {share('b', lambda m: abs(m) > 0.45):.0f} %, c {share('c', lambda m: abs(m) > 0.45):.0f} %."
    )
    _plot_lateral(rows, folder / "fig6_lateral.png")
    return lines + ["", "![Fig. 6](fig6_lateral.png)"]


def _section_fig7(folder: Path) -> list[str]:
    lines = ["", "## Fig. 7: auxiliary tasks", ""]
    aux_path = folder / "aux_tasks.csv"
    if not aux_path.is_file():
        return lines + ["No data yet: `binpick report --aux-store runs/6dof/attempts.sqlite`."]
    rows = _read_csv(aux_path)
    sizes = sorted({r["attempts"] for r in rows})
    lines += ["| variant | " + " | ".join(f"{int(n)} attempts" for n in sizes) + " |", "|---|" + "---|" * len(sizes)]
    for variant in sorted({r["variant"] for r in rows}):
        values = {r["attempts"]: r["validation_bce"] for r in rows if r["variant"] == variant}
        lines.append(f"| {variant} | " + " | ".join(f"{values[n]:.4f}" if n in values else "--" for n in sizes) + " |")
    _plot_aux(rows, folder / "fig7_aux_tasks.png")
    return lines + ["", "![Fig. 7](fig7_aux_tasks.png)"]


def _section_curves(folder: Path) -> list[str]:
    from ..pretrained import SHIPPED, model_path

    lines = ["", "## Learning curves", ""]
    curves = {}
    for name in SHIPPED:
        try:
            curves[name] = _read_csv(model_path(name) / "curve.csv")
        except (FileNotFoundError, ValueError):
            continue
    for name, rows in curves.items():
        last = rows[-1]
        window = int(rows[-1]["attempts"] - rows[-2]["attempts"]) if len(rows) > 1 else int(last["attempts"])
        lines.append(
            f"- `{name}`: {int(last['attempts'])} attempts; training grasp rate over the last {window} "
            f"attempts {100 * last['grasp_rate_since_last_model']:.1f} %, validation BCE "
            f"{last['validation_bce']:.3f}."
        )
    if curves:
        _plot_curves(curves, folder / "learning_curves.png")
        lines += ["", "![learning curves](learning_curves.png)"]
    return lines
