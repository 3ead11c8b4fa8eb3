#!/usr/bin/env bash
# One TDM learner update at reacher shapes: ours (1 and 2 threads) beside the PyTorch peer
# (../shared/peers/torch_tdm_update.py, Debian torch 1.13 + OpenBLAS) in the same command,
# so the ratio is measured under the same machine load.
#   bench/run_update_bench.sh [build-dir]   (default: build)
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-$here/build}
peer=${TDM_PEERS:-$here/../shared/peers}/torch_tdm_update.py
batch=${BATCH:-128}

echo "== tdm (C++/Eigen, -march=native), batch $batch"
ours=$("$build/bench/tdm_update_bench" --batch "$batch" --seconds 3 --repeats 5 --threads 1,2)
echo "$ours"
if [[ -f $peer ]] && /usr/bin/python3 -c "import torch" 2>/dev/null; then
  echo "== PyTorch peer, batch $batch"
  theirs=$(/usr/bin/python3 "$peer" --openblas --threads 1 2 --batch "$batch" --repeats 5 --iters 300 2>&1 | tail -n 20)
  echo "$theirs"
else
  echo "(PyTorch peer not available: apt-get install python3-torch libopenblas0-pthread)"
fi
