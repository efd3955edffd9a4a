#!/usr/bin/env bash
# The comparisons of issue 32's rule for world-v1 (docs/experiments.md, "One default model over a
# world we did not make"): the candidate checkpoint against sim-6dof-v8, sim-anycell-v1 and
# sim-lateral-v1 (learned lateral), paired, 12 episodes per row, development seeds from 7,560,000.
#   MUJOCO_GL=egl bash experiments/world_v1_compare.sh CHECKPOINT_FOLDER [OUT_FOLDER]
# Each row writes OUT_FOLDER/ROW.json (default results/compare/world-v1); the candidate drives the
# episodes and every other model is tried on the same scenes.  Rows run one after another and a row
# already written is skipped, so the script can be run again after an interruption.
set -euo pipefail
candidate="${1:?the candidate checkpoint folder}"
out="${2:-results/compare/world-v1}"
mkdir -p "$out"
variants=(world:model="$candidate" v8:model=sim-6dof-v8 anycell:model=sim-anycell-v1 "lateral:model=sim-lateral-v1,lateral=learned")
seed=7560000
for row in 20-of-30 held-out-20-of-30 camera-tilt held-out-5-of-20; do
    objects=()
    [ "$row" = held-out-5-of-20 ] && objects=(--objects ycb)
    if [ ! -s "$out/$row.json" ]; then
        binpick compare "${variants[@]}" --scenario "$row" --episodes 12 --first-seed "$seed" "${objects[@]}" \
            --out "$out/$row.json"
    fi
    seed=$((seed + 100))
done
