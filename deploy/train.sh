#!/usr/bin/env bash
# The main job: install, build, then train TDM on reacher7dof with the paper's reacher
# settings (deploy/configs/reacher7dof.pbtxt, 10k env steps: about 5 minutes on 2 cores)
# with tdm-run: the learner and an actor as separate nodes in one process over LCM memq://.
# Progress lines every second; results in runs/<name>/ (progress.csv, config.pbtxt,
# checkpoint.pb).
#   deploy/train.sh [--config FILE] [--actors N] [--set field=value ...]
# TDM_TRAINER=tdm-train runs the deterministic single-loop trainer instead.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/deploy/setup.sh"
args=("$@")
[[ " ${args[*]-} " == *" --config "* ]] || args=(--config "$root/deploy/configs/reacher7dof.pbtxt" "${args[@]}")
cd "$root"
exec "${BUILD_DIR:-$root/build}/apps/${TDM_TRAINER:-tdm-run}" "${args[@]}"
