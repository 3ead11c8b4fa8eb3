#!/usr/bin/env bash
# Planner latency (bench/RESULTS.md section 6), against an existing build:
#   1. tdm_planner_bench: eq. 8 goal_sampling, 10,000 candidates, reacher shapes, 1 and 2
#      threads, beside the fp32 FMA roofline and the same GEMMs alone (ReLU nets as the peer;
#      then the softplus critic the reacher config trains)
#   2. the PyTorch peer (torch_planner_forward.py from the folder TDM_PEERS names, outside this
#      repository), same shapes, same command
#   3. tdm_planner_service_bench: round trip through the tdm-planner node over udpm with 1
#      and 4 closed-loop clients
#   bench/run_planner_bench.sh [build-dir]
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-$here/build}
peer=${TDM_PEERS:-/nonexistent}/torch_planner_forward.py  # optional: the peer lives outside this repository
url=${URL:-udpm://239.255.76.67:7669?ttl=0}
export TDM_LOG_LEVEL=${TDM_LOG_LEVEL:-warn}
date -u +"== %Y-%m-%d %H:%M:%S UTC, $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg)"

echo "== 1. tdm planner (goal_sampling, 10000 candidates), ReLU nets"
ours=$("$build/bench/tdm_planner_bench" --repeats 60 --threads 1,2)
echo "$ours"
echo "== 1. tdm planner, bf16 precision (planner.precision: BF16), ReLU nets; roofline = bf16 dot peak"
bf=$("$build/bench/tdm_planner_bench" --repeats 60 --threads 1,2 --precision bf16)
echo "$bf"
echo "== 1. tdm planner, softplus critic (deploy/configs/reacher7dof.pbtxt), fp32 and bf16"
"$build/bench/tdm_planner_bench" --repeats 30 --threads 1,2 --activation softplus
"$build/bench/tdm_planner_bench" --repeats 30 --threads 1,2 --activation softplus --precision bf16

echo "== 1. softplus, ours vs the Eigen log1p form"
"$build/bench/tdm_softplus_bench"

p50() { echo "$1" | awk -v t="$2" '$2 == "threads="t {for (i=1;i<=NF;i++) if ($i ~ /^p50_ms=/) {sub("p50_ms=","",$i); print $i}}'; }
roof() { echo "$1" | awk -v t="$2" '$2 == "threads="t {for (i=1;i<=NF;i++) if ($i ~ /^roofline_ms=/) {sub("roofline_ms=","",$i); print $i}}'; }
o1=$(p50 "$ours" 1); o2=$(p50 "$ours" 2); r1=$(roof "$ours" 1); r2=$(roof "$ours" 2)
b1=$(p50 "$bf" 1); b2=$(p50 "$bf" 2); q1=$(roof "$bf" 1); q2=$(roof "$bf" 2)

if [[ -f $peer ]] && /usr/bin/python3 -c "import torch" 2>/dev/null; then
  echo "== 2. PyTorch peer"
  theirs=$(/usr/bin/python3 "$peer" --threads 1 2 --repeats 60 2>&1 | grep "plan p50")
  echo "$theirs"
  t1=$(echo "$theirs" | awk '/^threads=1 / {for (i=1;i<=NF;i++) if ($i == "p50") print $(i+1)}')
  t2=$(echo "$theirs" | awk '/^threads=2 / {for (i=1;i<=NF;i++) if ($i == "p50") print $(i+1)}')
  echo "== summary (p50 ms; roofline = GEMM FLOPs / measured FMA peak)"
  awk -v o1="$o1" -v o2="$o2" -v r1="$r1" -v r2="$r2" -v t1="$t1" -v t2="$t2" \
      -v b1="$b1" -v b2="$b2" -v q1="$q1" -v q2="$q2" 'BEGIN {
    best = (t1 < t2) ? t1 : t2
    printf "fp32 1 thread : tdm %6.2f = %.2fx fp32 roofline (%.2f); torch %6.2f -> tdm %.2fx faster\n", o1, o1 / r1, r1, t1, t1 / o1
    printf "fp32 2 threads: tdm %6.2f = %.2fx fp32 roofline (%.2f); torch %6.2f -> tdm %.2fx faster; vs torch best (%.2f) %.2fx\n", o2, o2 / r2, r2, t2, t2 / o2, best, best / o2
    printf "bf16 1 thread : tdm %6.2f = %.2fx bf16 roofline (%.2f); torch %6.2f -> tdm %.2fx faster\n", b1, b1 / q1, q1, t1, t1 / b1
    printf "bf16 2 threads: tdm %6.2f = %.2fx bf16 roofline (%.2f); torch %6.2f -> tdm %.2fx faster; vs torch best (%.2f) %.2fx\n", b2, b2 / q2, q2, t2, t2 / b2, best, best / b2
  }'
else
  echo "(PyTorch peer not available: set TDM_PEERS to its folder; apt-get install python3-torch libopenblas0-pthread)"
fi

echo "== 3. through the tdm-planner node over $url (route: $(ip route get "$(echo "$url" | sed -E 's|^udpm://([0-9.]+):.*|\1|')" 2>/dev/null | head -1 || echo '?'))"
"$build/bench/tdm_planner_service_bench" --url "$url" --clients 1,4 --seconds 8 --threads 2 2>/dev/null
