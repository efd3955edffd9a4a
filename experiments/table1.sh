#!/usr/bin/env bash
# Table I of REPORT.md with this release's defaults, row by row on the benchmark seeds (from 0):
# >= 100 attempts per row, 20 of 30 with 900 and held-out 20 of 30 with 300.
#   MUJOCO_GL=egl bash experiments/table1.sh [OUT_FOLDER [BENCH_OPTION ...]]     (default results/bench)
# The shipped model of each scenario by default; the other columns of the report:
#   ROWS="1-of-1 1-of-5 5-of-20 20-of-30 short-fingers unknown-1-of-1 unknown-5-of-20 camera-tilt clutter
#         held-out-5-of-20 held-out-20-of-30 held-out-clutter" \
#     bash experiments/table1.sh results/bench-lateral --model sim-lateral-v1 --lateral learned
#   ROWS="20-of-30 held-out-5-of-20 held-out-20-of-30 held-out-clutter" \
#     bash experiments/table1.sh results/bench-anycell --model sim-anycell-v1
#   POLICY=random ROWS="1-of-1 5-of-20 20-of-30 short-fingers unknown-5-of-20 camera-tilt clutter" \
#     bash experiments/table1.sh results/bench           (and POLICY=heuristic)
# A row whose JSON is already in OUT_FOLDER is skipped, so the script can be run again after an
# interruption and picks up at the first missing row.
set -euo pipefail
out="${1:-results/bench}"
shift || true
policy="${POLICY:-model}"
rows="${ROWS:-1-of-1 1-of-5 5-of-20 20-of-30 planar planar+model short-fingers short-fingers-planar \
unknown-1-of-1 unknown-5-of-20 camera-tilt camera-tilt-planar clutter held-out-5-of-20 held-out-20-of-30 \
held-out-clutter}"
mkdir -p "$out"
for row in $rows; do
    attempts=100
    [ "$row" = 20-of-30 ] && [ "$policy" = model ] && attempts=900
    [ "$row" = held-out-20-of-30 ] && attempts=300
    [ "$row" = 20-of-30 ] && [ "$policy" = model ] && [ "$#" -gt 0 ] && attempts=300
    if [ ! -s "$out/$row.$policy.json" ]; then
        echo "$(date -u +%H:%M:%S) $row $policy ($attempts attempts) $*"
        binpick bench "$row" --policy "$policy" --attempts "$attempts" --out "$out" "$@"
    fi
done
