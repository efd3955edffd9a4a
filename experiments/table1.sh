#!/usr/bin/env bash
# Table I of REPORT.md with this release's defaults: every scenario with its shipped model on the
# benchmark seeds (from 0), >= 100 attempts per row, 20 of 30 with 900 and held-out 20 of 30 with 300.
#   MUJOCO_GL=egl bash experiments/table1.sh [OUT_FOLDER]      (default results/bench)
# One scenario at a time; a row whose JSON is already in OUT_FOLDER is skipped, so the script can be
# run again after an interruption and picks up at the first missing row.
set -euo pipefail
out="${1:-results/bench}"
mkdir -p "$out"
for row in 1-of-1 1-of-5 5-of-20 20-of-30 planar planar+model short-fingers short-fingers-planar \
        unknown-1-of-1 unknown-5-of-20 camera-tilt camera-tilt-planar clutter \
        held-out-5-of-20 held-out-20-of-30 held-out-clutter; do
    attempts=100
    [ "$row" = 20-of-30 ] && attempts=900
    [ "$row" = held-out-20-of-30 ] && attempts=300
    if [ ! -s "$out/$row.model.json" ]; then
        echo "$(date -u +%H:%M:%S) $row ($attempts attempts)"
        binpick bench "$row" --policy model --attempts "$attempts" --out "$out"
    fi
done
