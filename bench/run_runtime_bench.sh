#!/usr/bin/env bash
# The distributed runtime benches (bench/RESULTS.md section 4), run against an existing
# build (this script builds nothing), with a summary against the issue's targets:
#   1. tdm_transport_bench        4 publisher processes -> learner side over udpm: no
#                                 unrecovered loss at 20k transitions/s
#   2. tdm_weights_latency_bench  reacher policy publish -> applied: p99 under 20 ms
#   3. tdm_actor_bench            rollout env steps/s >= 70% of raw MujocoEnv::Step
#   bench/run_runtime_bench.sh [build-dir]     (default: ./build)
# Env: URL (udpm://239.255.76.67:7668?ttl=0), RATES (5000,10000,20000,40000), PER_RATE_S (5),
# VERSIONS (250). udpm needs a multicast route (an interface with one, or
# `ip route add 224.0.0.0/4 dev lo` on a loopback-only host).
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-$here/build}
url=${URL:-udpm://239.255.76.67:7668?ttl=0}
rates=${RATES:-5000,10000,20000,40000}
seconds=${PER_RATE_S:-5}
versions=${VERSIONS:-250}
bin=$build/bench
for b in tdm_transport_bench tdm_weights_latency_bench tdm_actor_bench; do
  [[ -x $bin/$b ]] || { echo "missing $bin/$b: cmake --build $build --target $b" >&2; exit 2; }
done
# the learner's progress lines go to stderr; keep stdout for the numbers
export TDM_LOG_LEVEL=${TDM_LOG_LEVEL:-warn}

date -u +"== %Y-%m-%d %H:%M:%S UTC, $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg)"
group=$(echo "$url" | sed -E 's|^udpm://([0-9.]+):.*|\1|')
echo "== route to $group: $(ip route get "$group" 2>/dev/null | head -1 || echo '(ip not available)')"

echo "== 1. transport: mirror receiver (LearnerNode's gap/resend protocol), batch 50"
t_mirror=$("$bin/tdm_transport_bench" --url "$url" --rates "$rates" --seconds "$seconds" --batch 50)
echo "$t_mirror"
echo "== 1. transport: the real LearnerNode as receiver (updates running), batch 50"
t_learner=$("$bin/tdm_transport_bench" --url "$url" --rates "$rates" --seconds "$seconds" --batch 50 --receiver learner)
echo "$t_learner"
echo "== 1. transport: ActorNode's reacher batches (one 100-step episode per message), real LearnerNode"
t_b100=$("$bin/tdm_transport_bench" --url "$url" --rates 20000,40000 --seconds "$seconds" --batch 100 --receiver learner)
echo "$t_b100"
echo "== 1. transport: 1% of first sends skipped on purpose at 20k/s (recovery), mirror then LearnerNode"
t_loss=$("$bin/tdm_transport_bench" --url "$url" --rates 20000 --seconds "$seconds" --batch 50 --inject-loss 0.01)
echo "$t_loss"
t_loss_l=$("$bin/tdm_transport_bench" --url "$url" --rates 20000 --seconds "$seconds" --batch 50 --inject-loss 0.01 \
  --receiver learner)
echo "$t_loss_l"

echo "== 2. weights publish -> applied, reacher policy, $versions versions at 10 Hz"
w=$("$bin/tdm_weights_latency_bench" --url "$url" --versions "$versions" --hz 10)
echo "$w"

echo "== 3. actor env steps/s, reacher7dof"
a=$("$bin/tdm_actor_bench" --seconds 2 --repeats 5)
echo "$a"

field() {  # field KEY LINE -> value of KEY=value
  echo "$2" | tr ' ' '\n' | awk -F= -v k="$1" '$1 == k {print $2; exit}'
}
at20k() { echo "$1" | grep '^offered=20000 ' | head -1; }

echo "== summary (targets from the issue)"
for name in mirror learner; do
  if [[ $name == mirror ]]; then line=$(at20k "$t_mirror"); else line=$(at20k "$t_learner"); fi
  printf "transport 20k/s (%-7s): delivered %s/s, first-time lost %s of %s batches, recovered %s, unrecovered %s  [target: 0 unrecovered]\n" \
    "$name" "$(field delivered "$line")" "$(field first_time_lost "$line")" "$(field batches "$line")" \
    "$(field recovered "$line")" "$(field unrecovered "$line")"
done
line=$(echo "$t_loss" | grep '^offered=')
printf "transport 20k/s, 1%% injected (mirror):  first-time lost %s, recovered %s, unrecovered %s\n" \
  "$(field first_time_lost "$line")" "$(field recovered "$line")" "$(field unrecovered "$line")"
line=$(echo "$t_loss_l" | grep '^offered=')
printf "transport 20k/s, 1%% injected (learner): first-time lost %s, recovered %s, unrecovered %s\n" \
  "$(field first_time_lost "$line")" "$(field recovered "$line")" "$(field unrecovered "$line")"
for r in assembler actor memq; do
  line=$(echo "$w" | grep "^receiver=$r ")
  printf "weights %-9s: p50 %s ms, p99 %s ms, max %s ms, %s of %s versions applied  [target: p99 < 20 ms]\n" "$r" \
    "$(field p50_ms "$line")" "$(field p99_ms "$line")" "$(field max_ms "$line")" "$(field applied "$line")" \
    "$(field published "$line")"
done
med() { echo "$a" | awk -v k="$1" '$1 == k {for (i = 2; i <= NF; i++) if ($i ~ /^median=/) {sub("median=", "", $i); print $i; exit}}'; }
ratio_raw=$(echo "$a" | awk '/^ratio rollout\/env_raw / {sub("median=", "", $3); print $3}')
ratio_replay=$(echo "$a" | awk '/^ratio rollout\/env_replay / {sub("median=", "", $3); print $3}')
printf "actor: rollout %s env steps/s; raw env (fixed action) %s -> ratio %s; raw env replaying the rollout's actions %s -> ratio %s; mj_step %s/s  [target: ratio >= 0.70]\n" \
  "$(med rollout)" "$(med env_raw)" "$ratio_raw" "$(med env_replay)" "$ratio_replay" "$(med mj_step)"
