#!/usr/bin/env bash
# One TDM learner update at reacher shapes: ours (1 and 2 threads) beside the PyTorch peer
# (../shared/peers/torch_tdm_update.py, Debian torch 1.13 + OpenBLAS) in the same command,
# so the ratio is measured under the same machine load. Prints both and a summary.
#   bench/run_update_bench.sh [build-dir]      (BATCH=128 by default)
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-$here/build}
peer=${TDM_PEERS:-$here/../shared/peers}/torch_tdm_update.py
batch=${BATCH:-128}
peak_gflops=201  # REFERENCE.md §7: one core, fp32 AVX-512 FMA, measured

echo "== tdm (C++, AVX-512 GEMM kernel), batch $batch"
ours=$("$build/bench/tdm_update_bench" --batch "$batch" --seconds 3 --repeats 5 --threads 1,2)
echo "$ours"
ours1=$(echo "$ours" | awk '/threads=1/ {for (i=1;i<=NF;i++) if ($i ~ /^median=/) {sub("median=","",$i); print $i}}')
ours2=$(echo "$ours" | awk '/threads=2/ {for (i=1;i<=NF;i++) if ($i ~ /^median=/) {sub("median=","",$i); print $i}}')
gflop=$(echo "$ours" | awk '/threads=1/ {for (i=1;i<=NF;i++) if ($i ~ /^GFLOP\/update=/) {sub("GFLOP/update=","",$i); print $i}}')

if [[ -f $peer ]] && /usr/bin/python3 -c "import torch" 2>/dev/null; then
  echo "== PyTorch peer, batch $batch"
  theirs=$(/usr/bin/python3 "$peer" --openblas --threads 1 2 --batch "$batch" --repeats 5 --iters 300 2>&1 | grep "updates/s")
  echo "$theirs"
  torch1=$(echo "$theirs" | awk '/threads=1 / {for (i=1;i<=NF;i++) if ($i == "clean-median") print $(i+1)}')
  torch2=$(echo "$theirs" | awk '/threads=2 / {for (i=1;i<=NF;i++) if ($i == "clean-median") print $(i+1)}')
  echo "== summary (updates/s, batch $batch, ${gflop} GFLOP/update)"
  awk -v o1="$ours1" -v o2="$ours2" -v t1="$torch1" -v t2="$torch2" -v g="$gflop" -v peak="$peak_gflops" 'BEGIN {
    best = (t1 > t2) ? t1 : t2
    printf "tdm 1 core   %7.1f  = %.2fx torch 1 thread (%.1f); %.0f GFLOP/s = %.0f%% of one core fp32 peak (%d)\n", o1, o1 / t1, t1, o1 * g, 100 * o1 * g / peak, peak
    printf "tdm 2 cores  %7.1f  = %.2fx torch 2 threads (%.1f), %.2fx torch best (%.1f); %.2fx our 1 core\n", o2, o2 / t2, t2, o2 / best, best, o2 / o1
  }'
else
  echo "(PyTorch peer not available: apt-get install python3-torch libopenblas0-pthread)"
fi
