#!/usr/bin/env bash
# Plan modes on trained runs (bench/RESULTS.md section 7): for each run folder, the same 10
# evaluation episodes with eq. 9 (direct), eq. 8 (goal_sampling) and eq. 7 (multi_step), with
# and without CEM, without (lambda 0) and with (lambda 1) the eq. 6 feasibility penalty.
#   bench/run_plan_modes_eval.sh RUN_DIR... > eval.txt; bench/summarize_plan_modes.py eval.txt
# Env: BUILD (default ./build), EPISODES (10), THREADS (1).
set -u
here=$(cd "$(dirname "$0")/.." && pwd)
bin=${BUILD:-$here/build}/apps/tdm-eval
for run in "$@"; do
  name=$(basename "$run")
  seed=$(grep -E '^seed:' "$run/config.pbtxt" | awk '{print $2}')
  echo "== seed ${seed:-?} lambda 0 ($name)"
  "$bin" --run "$run" --episodes "${EPISODES:-10}" --seed 1 --set planner.threads="${THREADS:-1}" --set planner.constraint_weight=0 \
    --modes direct,goal_sampling,goal_sampling+cem,multi_step,multi_step+cem
  echo "== seed ${seed:-?} lambda 1 ($name)"
  "$bin" --run "$run" --episodes "${EPISODES:-10}" --seed 1 --set planner.threads="${THREADS:-1}" --set planner.constraint_weight=1 \
    --modes goal_sampling,goal_sampling+cem,multi_step,multi_step+cem
done
