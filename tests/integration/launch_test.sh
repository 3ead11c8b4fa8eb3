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
# robots through launch.sh: the sims come up e-stopped and launch.sh releases them; an
# operator's engage stops the bridge, which hears the release and goes on; the run finishes
wait_for() {  # FILE TEXT: until FILE holds TEXT (60 s)
  for _ in $(seq 600); do grep -qF "$2" "$1" 2>/dev/null && return 0; sleep 0.1; done
  fail "$1 never said: $2 ($(tail -n 5 "$1" 2>/dev/null))"
}
arm_logs=$tmp/logs4
# a budget no test reaches: the launch is stopped with SIGTERM once the bridge is released
BUILD_DIR=$build "$src/deploy/launch.sh" --config "$src/deploy/configs/point2d.pbtxt" --url "$url" \
  --logs "$arm_logs" --bridge --robot-sim --actors 1 --set run.env_steps=10000000 --set run.output_dir="$tmp/runs" \
  --set run.name=arm --set robot.status_timeout_ms=100 > "$tmp/arm.out" 2>&1 &
arm_pid=$!
wait_for "$arm_logs/estop.log" "the robot's status shows it"
wait_for "$arm_logs/learner.log" "actor 0 joined"  # the bridge listens: it steps the robot
estop() {
  "$build/apps/tdm-estop" "$1" --run-id arm --robot-prefix ARM0_ --lcm-url "$url" --reason test \
    --robot-key "$arm_logs/robot.key" --wait-s 30 > /dev/null || fail "tdm-estop $1 failed"
}
estop engage
wait_for "$arm_logs/actor-0.log" "e-stop engaged by tdm-estop: test"
estop release
wait_for "$arm_logs/actor-0.log" "e-stop released by tdm-estop"
kill -TERM "$arm_pid"
wait "$arm_pid"; rc=$?
((rc == 143)) || fail "the bridge launch exited $rc on SIGTERM, expected 143: $(tail -n 20 "$tmp/arm.out")"
[[ -s $tmp/runs/arm/checkpoint.pb ]] || fail "no checkpoint after the bridge launch was stopped"
echo "PASS (launch): overlay starts the planner, refused configs stop the launch, a bridge hears the release"
