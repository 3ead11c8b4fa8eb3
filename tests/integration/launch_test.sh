#!/usr/bin/env bash
# deploy/launch.sh end to end on point2d over udpm: an overlay that turns on the planner
# service makes the launch start a planner (the resolved config decides, not a grep of one
# file), the run finishes with the overlay in its resolved config; a node whose config is
# refused (exit 2) stops the launch with exit 2 instead of being restarted forever.
#   launch_test.sh BUILD_DIR SOURCE_DIR
set -uo pipefail
build=$1 src=$2
tmp=$(mktemp -d /tmp/tdm_launch_XXXX)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL (launch): $*"; exit 1; }
if ! ip route get 239.255.76.67 >/dev/null 2>&1; then
  echo "SKIP (launch): no route for multicast; add one with: sudo ip route add 224.0.0.0/4 dev lo"
  exit 0
fi
url="udpm://239.255.76.$((100 + RANDOM % 100)):$((20000 + RANDOM % 20000))?ttl=0"
# launch TIMEOUT_S LOGS ARGS...: point2d plus ARGS; sets out (the launch's output) and rc
launch() {
  local timeout_s=$1 logs=$2
  shift 2
  out=$(BUILD_DIR=$build timeout "$timeout_s" "$src/deploy/launch.sh" --config "$src/deploy/configs/point2d.pbtxt" \
    --url "$url" --logs "$tmp/$logs" "$@" 2>&1)
  rc=$?
}

printf 'control { use_planner_service: true mode: GOAL_SAMPLING }\nplanner { num_candidates: 200 threads: 1 }\n' \
  > "$tmp/service.pbtxt"
launch 120 logs --config "$tmp/service.pbtxt" --actors 1 \
  --set run.env_steps=600 --set run.output_dir="$tmp/runs" --set run.name=svc
((rc == 0)) || fail "service launch exited $rc: $out"
grep -q "1 planner(s)" <<<"$out" || fail "the overlay's use_planner_service started no planner: $out"
grep -q "^  mode: GOAL_SAMPLING" "$tmp/runs/svc/config.pbtxt" || fail "the overlay did not reach the learner"
[[ -s $tmp/runs/svc/checkpoint.pb ]] || fail "no checkpoint after the run"

# the planner service with the policy as the mode: the actor refuses it
printf 'control { use_planner_service: true }\n' > "$tmp/refused.pbtxt"
launch 60 logs2 --config "$tmp/refused.pbtxt" --actors 1 \
  --set run.env_steps=600 --set run.output_dir="$tmp/runs" --set run.name=refused
((rc == 2)) || fail "a refused actor config: launch exited $rc, expected 2: $out"
grep -q "actor-0 exited with code 2" <<<"$out" || fail "no word of the refused actor: $out"
(( $(grep -c "restarting" <<<"$out") == 0 )) || fail "a refused config was restarted: $out"

# a config the learner refuses is caught before any node starts
launch 30 logs3 --set optim.batch_size=-1
((rc == 2)) || fail "a bad --set: launch exited $rc, expected 2: $out"
grep -q "optim.batch_size: -1" <<<"$out" || fail "the bad field is not named: $out"
echo "PASS (launch): overlay starts the planner, refused configs stop the launch"
