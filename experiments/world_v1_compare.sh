#!/usr/bin/env bash
# The comparisons of issue 32's rule for world-v1 (docs/experiments.md, "One default model over a
# world we did not make"): the candidate checkpoint against sim-6dof-v8, sim-anycell-v1 and
# sim-lateral-v1 (learned lateral), paired, 12 episodes per row, development seeds from 7,560,000.
#   MUJOCO_GL=egl bash experiments/world_v1_compare.sh CHECKPOINT_FOLDER [OUT_FOLDER]
# Each row writes OUT_FOLDER/ROW.json (default results/compare/world-v1); see default_compare.sh.
set -euo pipefail
CANDIDATE_NAME=world exec bash "$(dirname "$0")/default_compare.sh" "${1:?the candidate checkpoint folder}" \
    "${2:-results/compare/world-v1}" 7560000
