#!/usr/bin/env bash
# Floods at a running point2d run (tdm-learner and two tdm-actors over udpm on loopback):
# 1 MB and 60 kB datagrams with forged trailers on channels the nodes subscribe to, and small
# datagrams on random channel names, TDM_FLOOD_S seconds each (default 10). Each flood is aimed
# first at the learner with the actors paused, then at the actors with the learner paused, so
# the run cannot end before every node has been flooded, however fast the machine. Every node's
# RSS (sampled every 0.2 s) must stay under 300 MB, and the run must then reach its budget.
#   flood_test.sh BUILD_DIR SOURCE_DIR
set -uo pipefail
build=$1 src=$2
seconds=${TDM_FLOOD_S:-10}
work=$(mktemp -d /tmp/tdm_flood_XXXX)
trap 'kill -CONT $(jobs -p) 2>/dev/null; kill -9 $(jobs -p) 2>/dev/null; rm -rf "$work"' EXIT
cd "$work"
fail() { echo "FAIL (flood): $*"; for f in "$work"/*.log; do echo "--- $f"; tail -n 8 "$f"; done; exit 1; }
url="udpm://239.255.76.67:${TDM_FLOOD_PORT:-7699}?ttl=0"  # TDM_FLOOD_PORT: a port of its own
if ! ip route get 239.255.76.67 >/dev/null 2>&1; then
  echo "SKIP (flood): no route for multicast; add one with: sudo ip route add 224.0.0.0/4 dev lo"
  exit 0
fi
"$build/apps/tdm-keygen" "$work/run.key" > /dev/null || fail "tdm-keygen failed"
"$build/apps/tdm-keygen" --role actor --from "$work/run.key" "$work/actor.key" > /dev/null || fail "tdm-keygen --role failed"
common=(--config "$src/deploy/configs/point2d.pbtxt" --lcm-url "$url" --set run.output_dir="$work/runs"
  --set run.env_steps=4000)
"$build/apps/tdm-learner" "${common[@]}" --key "$work/run.key" > learner.log 2>&1 &
learner=$!
"$build/apps/tdm-actor" "${common[@]}" --key "$work/actor.key" --actor-id 0 > actor-0.log 2>&1 &
actor0=$!
"$build/apps/tdm-actor" "${common[@]}" --key "$work/actor.key" --actor-id 1 > actor-1.log 2>&1 &
actor1=$!
rss_kb() { awk '/^VmRSS/ {print $2}' "/proc/$1/status" 2>/dev/null || echo 0; }
declare -A peak=([learner]=0 [actor-0]=0 [actor-1]=0)
sample() {
  for node in learner actor-0 actor-1; do
    local pid; case $node in learner) pid=$learner ;; actor-0) pid=$actor0 ;; actor-1) pid=$actor1 ;; esac
    local kb; kb=$(rss_kb "$pid"); ((kb > peak[$node])) && peak[$node]=$kb
  done
}
# the run is going: a first evaluation row past 0 steps
for _ in $(seq 600); do
  [[ $(tail -n 1 "$work/runs/point2d/progress.csv" 2>/dev/null | cut -d, -f1) =~ ^[1-9][0-9]*$ ]] && break
  kill -0 "$learner" 2>/dev/null || fail "the learner exited before the floods"
  sleep 0.1
done
# Random channel names: LCM keeps an entry per name it hears, and the bus renews its lcm_t
# under such a flood (lcmtypes/lcm_bus.h), so the flood needs no cap. TDM_FLOOD_MAX_CHANNELS
# caps the names sent (0, the default: none).
max_channels=${TDM_FLOOD_MAX_CHANNELS:-0}
flood() {  # flood mode $1 for $seconds s while sampling RSS
  local cap=0; [[ $1 == channels ]] && cap=$max_channels
  "$build/tests/integration/tdm-flood" "$url" "$1" "$seconds" "$cap" >> flood.log 2>&1 &
  local flooder=$!
  while kill -0 "$flooder" 2>/dev/null; do sample; sleep 0.2; done
  wait "$flooder" || fail "tdm-flood $1 failed"
}
for mode in ${TDM_FLOOD_MODES:-big mid channels}; do  # TDM_FLOOD_MODES: a subset
  kill -STOP "$actor0" "$actor1"
  flood "$mode"  # at the learner
  kill -CONT "$actor0" "$actor1"
  kill -STOP "$learner"
  flood "$mode"  # at the actors (they run on to the budget and wait)
  kill -CONT "$learner"
  echo "after the $mode floods: peak RSS learner $((peak[learner] / 1024)) MB, actor-0 $((peak[actor-0] / 1024)) MB, actor-1 $((peak[actor-1] / 1024)) MB"
  for node in learner actor-0 actor-1; do
    ((peak[$node] < 300 * 1024)) || fail "$node reached $((peak[$node] / 1024)) MB RSS under the $mode flood (expected < 300 MB)"
  done
done
for _ in $(seq 1200); do kill -0 "$learner" 2>/dev/null || break; sample; sleep 0.1; done
wait "$learner"; rc=$?
((rc == 0)) || fail "the learner exited $rc after the floods"
last=$(tail -n 1 "$work/runs/point2d/progress.csv" | cut -d, -f1)
[[ $last =~ ^[0-9]+$ ]] && ((last >= 4000)) || fail "the run did not reach its budget: its last row is at $last env steps (expected 4000 or the episode end past it)"
for pid in $actor0 $actor1; do
  for _ in $(seq 300); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
done
echo "flood: $(tr '\n' ';' < flood.log)"
echo "PASS (flood): the floods (${TDM_FLOOD_MODES:-big mid channels}) of ${seconds} s at the learner and at the actors; peak RSS learner $((peak[learner] / 1024)) MB, actor-0 $((peak[actor-0] / 1024)) MB, actor-1 $((peak[actor-1] / 1024)) MB; the run reached its budget"
