#!/usr/bin/env bash
# The main job: install, build, then train TDM on reacher7dof with the paper's reacher
# settings (deploy/configs/reacher7dof.pbtxt, 10k env steps: about 5 minutes on 2 cores).
# Progress lines every 5 s; results in runs/<name>/ (progress.csv, config.pbtxt, checkpoint.pb).
#   deploy/train.sh [--config FILE] [--set field=value ...]
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/deploy/setup.sh"
args=("$@")
[[ " ${args[*]-} " == *" --config "* ]] || args=(--config "$root/deploy/configs/reacher7dof.pbtxt" "${args[@]}")
cd "$root"
exec "${BUILD_DIR:-$root/build}/learner/node/tdm-train" "${args[@]}"
