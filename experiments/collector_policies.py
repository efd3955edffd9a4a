"""How a learned-lateral run's collectors fared with each lateral policy and variant.

Run:  python experiments/collector_policies.py runs/lateral-home-v1 [--from 8001] [--json out.json]

A run with ``model_based_share`` draws each episode's policy (model-based or learned) at random
(:meth:`binpick.learn.config.LearnConfig.lateral_policy_for`), so the success rates of the two
policies over the same stretch of attempts are a randomized comparison, though under the run's exploration
(Boltzmann or epsilon-greedy) and with the model changing as it goes: it describes the run, it is
no substitute for a paired comparison on development scenes.  The rates per executed variant are
of the grasps each variant was chosen for, so they are confounded by that choice.
"""

from __future__ import annotations

import argparse
import json
from collections import Counter
from pathlib import Path

from binpick import config as config_io
from binpick.data.store import AttemptStore
from binpick.learn.config import LearnConfig


def tally(run: Path, first: int) -> dict:
    """Attempts and successes per episode policy and per executed variant, from attempt ``first`` (1-based) on."""
    config = config_io.load(LearnConfig, run / "config.json")
    with AttemptStore(run / "attempts.sqlite", readonly=True) as store:
        attempts = store.attempts()[first - 1 :]
    counts: dict[str, Counter] = {"policy": Counter(), "policy_successes": Counter()}
    counts |= {"variant": Counter(), "variant_successes": Counter()}
    for attempt in attempts:
        policy = config.lateral_policy_for(attempt.episode)
        variant = attempt.controller.get("lateral_variant", "model")
        success = attempt.reward > 0.5
        counts["policy"][policy] += 1
        counts["policy_successes"][policy] += success
        counts["variant"][variant] += 1
        counts["variant_successes"][variant] += success
    return {
        "attempts": [first, first + len(attempts) - 1],
        "model_based_share": config.model_based_share,
        "by_policy": _rates(counts["policy"], counts["policy_successes"]),
        "by_variant": _rates(counts["variant"], counts["variant_successes"]),
    }


def _rates(totals: Counter, successes: Counter) -> dict:
    return {key: {"attempts": n, "successes": successes[key], "rate": successes[key] / n} for key, n in totals.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path)
    parser.add_argument("--from", dest="first", type=int, default=1, help="first attempt counted (1-based)")
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    result = tally(args.run, args.first)
    for group in ("by_policy", "by_variant"):
        for key, row in sorted(result[group].items()):
            print(f"{group[3:]:8s} {key:12s} {row['successes']:6d} / {row['attempts']:6d}  {100 * row['rate']:.1f} %")
    if args.json:
        args.json.write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
