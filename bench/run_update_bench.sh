#!/usr/bin/env bash
# One TDM learner update at reacher shapes, under every kernel this CPU runs (the GEMMs and
# the elementwise passes together: avx512, avx2, generic; 1 and 2 threads), beside the PyTorch
# peer (torch_tdm_update.py from the folder TDM_PEERS names, kept outside this repository;
# Debian torch 1.13 + OpenBLAS) in the same command,
# so the ratios are measured under the same machine load. Prints the CPU, its ISA, each
# kernel's share of its own FMA peak (measured by the bench) and a summary.
#   bench/run_update_bench.sh [build-dir]      (BATCH=128 by default)
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-$here/build}
peer=${TDM_PEERS:-/nonexistent}/torch_tdm_update.py  # optional: the peer lives outside this repository
batch=${BATCH:-128}

echo "== cpu: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'); avx2: $(grep -qw avx2 /proc/cpuinfo && echo yes || echo no); avx512: $(grep -o 'avx512[a-z_0-9]*' /proc/cpuinfo | sort -u | tr '\n' ' ')"
declare -A ours1 ours2 pct1
gflop=""
kernels=()
for k in avx512 avx2 generic; do
  out=$("$build/bench/tdm_update_bench" --kernel "$k" --batch "$batch" --seconds 3 --repeats 5 --threads 1,2 2>/dev/null) ||
    { echo "== kernel $k: cannot run here"; continue; }
  echo "== tdm (C++), kernel $k, batch $batch"
  echo "$out"
  kernels+=("$k")
  ours1[$k]=$(echo "$out" | awk '/threads=1 / {for (i=1;i<=NF;i++) if ($i ~ /^median=/) {sub("median=","",$i); print $i}}')
  ours2[$k]=$(echo "$out" | awk '/threads=2 / {for (i=1;i<=NF;i++) if ($i ~ /^median=/) {sub("median=","",$i); print $i}}')
  pct1[$k]=$(echo "$out" | awk '/threads=1 / {for (i=1;i<=NF;i++) if ($i ~ /^peak%=/) {sub("peak%=","",$i); print $i}}')
  gflop=$(echo "$out" | awk '/threads=1 / {for (i=1;i<=NF;i++) if ($i ~ /^GFLOP\/update=/) {sub("GFLOP/update=","",$i); print $i}}')
done

if [[ -f $peer ]] && /usr/bin/python3 -c "import torch" 2>/dev/null; then
  echo "== PyTorch peer, batch $batch"
  theirs=$(/usr/bin/python3 "$peer" --openblas --threads 1 2 --batch "$batch" --repeats 5 --iters 300 2>&1 | grep "updates/s")
  echo "$theirs"
  torch1=$(echo "$theirs" | awk '/threads=1 / {for (i=1;i<=NF;i++) if ($i == "clean-median") print $(i+1)}')
  torch2=$(echo "$theirs" | awk '/threads=2 / {for (i=1;i<=NF;i++) if ($i == "clean-median") print $(i+1)}')
  echo "== summary (updates/s, batch $batch, ${gflop} GFLOP/update)"
  for k in "${kernels[@]}"; do
    awk -v k="$k" -v o1="${ours1[$k]}" -v o2="${ours2[$k]}" -v p="${pct1[$k]}" -v t1="$torch1" -v t2="$torch2" -v g="$gflop" 'BEGIN {
      printf "%-8s 1 core  %7.1f = %.2fx torch 1 thread (%.1f); %.0f GFLOP/s = %s%% of its ISA peak\n", k, o1, o1 / t1, t1, o1 * g, p
      printf "%-8s 2 cores %7.1f = %.2fx torch 2 threads (%.1f); %.2fx our 1 core\n", k, o2, o2 / t2, t2, o2 / o1
    }'
  done
else
  echo "(PyTorch peer not available: set TDM_PEERS to its folder; apt-get install python3-torch libopenblas0-pthread)"
fi
