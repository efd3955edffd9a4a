#!/usr/bin/env bash
# A candidate 6-DoF model against today's three shipped models, paired, 12 episodes per row, on
# development seeds from FIRST_SEED (one hundred apart per row), as issue 32's rules ask
# (docs/experiments.md):
#   MUJOCO_GL=egl bash experiments/default_compare.sh CHECKPOINT_FOLDER OUT_FOLDER FIRST_SEED [ROW...]
# Rows (default: 20-of-30 held-out-20-of-30 camera-tilt held-out-5-of-20; held-out-5-of-20 with the
# held-out scanned set, --objects ycb).  Each row writes OUT_FOLDER/ROW.json; the candidate drives
# the episodes and every other model is tried on the same scenes.  A row already written is skipped,
# so the script can be run again after an interruption.  CANDIDATE_NAME (default cand) names the
# candidate in the results.
set -euo pipefail
candidate="${1:?the candidate checkpoint folder}"
out="${2:?the output folder}"
seed="${3:?the first development seed}"
shift 3
rows=("$@")
[ ${#rows[@]} -gt 0 ] || rows=(20-of-30 held-out-20-of-30 camera-tilt held-out-5-of-20)
mkdir -p "$out"
variants=("${CANDIDATE_NAME:-cand}":model="$candidate" v8:model=sim-6dof-v8 anycell:model=sim-anycell-v1 "lateral:model=sim-lateral-v1,lateral=learned")
for row in "${rows[@]}"; do
    objects=()
    [ "$row" = held-out-5-of-20 ] && objects=(--objects ycb)
    if [ ! -s "$out/$row.json" ]; then
        binpick compare "${variants[@]}" --scenario "$row" --episodes 12 --first-seed "$seed" "${objects[@]}" \
            --out "$out/$row.json"
    fi
    seed=$((seed + 100))
done
