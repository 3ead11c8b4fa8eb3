#!/usr/bin/env bash
# Installs, builds (warnings are errors) and runs the whole test suite.
#   deploy/test.sh [ctest args...]     e.g. deploy/test.sh -L unit
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build_dir=${BUILD_DIR:-$root/build}
"$root/deploy/setup.sh" -DTDM_WERROR=ON
cd "$build_dir"
ctest --output-on-failure -j "${JOBS:-$(nproc)}" --timeout 600 "$@"
