#!/usr/bin/env bash
# Cross-process integration tests: real tdm-learner and tdm-actor processes over LCM udpm
# on loopback (ttl=0), on point2d. Each case uses its own multicast port.
#   processes_test.sh BUILD_DIR SOURCE_DIR CASE
#   CASE: learn | kill_actor | kill_learner | bad_messages | planner | bridge
# planner: the actors explore through a tdm-planner process (eq. 8), which is killed with -9
# mid-run and restarted: the actors fall back to their policy meanwhile, then plan again.
# bridge: the actors are hardware bridges, each driving its own tdm-robot-sim process
# (lock-step) on ARM<i>_ROBOT_*; robot-sim 1 is killed with -9 mid-run and restarted: actor 1
# times out, waits, and carries on with the new driver; robot 2 is e-stopped for 1 s
# (tdm-estop) and released.
# Learning tolerance as tdm-train's test: final distance under a tenth of a random
# policy's (0.91 on point2d), i.e. < 0.09.
set -uo pipefail
build=$1 src=$2 case=$3
learner_bin=$build/apps/tdm-learner
actor_bin=$build/apps/tdm-actor
config=$src/deploy/configs/point2d.pbtxt
work=$(mktemp -d /tmp/tdm_processes_${case}_XXXX)
trap 'kill -9 $(jobs -p) 2>/dev/null; rm -rf "$work"' EXIT
cd "$work"
fail() { echo "FAIL ($case): $*"; for f in "$work"/*.log; do echo "--- $f"; tail -n 15 "$f"; done; exit 1; }

case $case in
  learn) port=7691 ;;
  kill_actor) port=7692 ;;
  kill_learner) port=7693 ;;
  bad_messages) port=7694 ;;
  planner) port=7695 ;;
  bridge) port=7696 ;;
  model_based) port=7697 ;;
  *) echo "unknown case $case"; exit 2 ;;
esac
url="udpm://239.255.76.67:$port?ttl=0"
# without a multicast route udpm cannot open (docs/design.md §4): skip, saying why
if ! ip route get 239.255.76.67 >/dev/null 2>&1; then
  echo "SKIP ($case): no route for multicast; add one with: sudo ip route add 224.0.0.0/4 dev lo"
  exit 0
fi
# every node signs and checks with the run key; the robot channels take the robot key
"$build/apps/tdm-keygen" "$work/run.key" > /dev/null || fail "tdm-keygen failed"
"$build/apps/tdm-keygen" "$work/robot.key" > /dev/null || fail "tdm-keygen failed"
common=(--config "$config" --lcm-url "$url" --key "$work/run.key" --set run.output_dir="$work/runs"
  --set run.checkpoint_every_env_steps=500)
extra=()
[[ $case == kill_learner ]] && extra=(--set run.env_steps=6000)
[[ $case == planner ]] && extra=(--set control.mode=GOAL_SAMPLING --set control.use_planner_service=true
  --set control.plan_timeout_ms=200 --set planner.threads=1 --set planner.num_candidates=256 --set run.env_steps=6000)
# the model-based baseline across processes: the algorithm overlay, its model on the wire to the
# planner service, which the actors plan through once the normalisation episodes are in
[[ $case == model_based ]] && extra=(--config "$src/deploy/configs/algorithms/model_based.pbtxt"
  --set control.use_planner_service=true --set control.plan_timeout_ms=200 --set planner.threads=1
  --set run.env_steps=2000 --set eval.episodes=20)  # 20 episodes: less noise against the bar
planner_bin=$build/apps/tdm-planner
start_planner() { "$planner_bin" "${common[@]}" "${extra[@]}" >> planner.log 2>&1 & planner_pid=$!; }

[[ $case == bridge ]] && extra=(--set robot.use_bridge=true --set robot.status_timeout_ms=100)
robot_sim_bin=$build/apps/tdm-robot-sim
start_robot_sim() {
  "$robot_sim_bin" "${common[@]}" "${extra[@]}" --robot-key "$work/robot.key" --robot-prefix "ARM$1_" \
    --sender "robot-sim-$1" >> "robot-sim-$1.log" 2>&1 &
  eval "robot_sim_pid_$1=$!"
}
robot_args() { [[ $case == bridge ]] && echo "--robot-prefix ARM$1_ --robot-key $work/robot.key"; }
# shellcheck disable=SC2046
start_actor() { "$actor_bin" "${common[@]}" "${extra[@]}" $(robot_args "$1") --actor-id "$1" >> "actor-$1.log" 2>&1 & eval "actor_pid_$1=$!"; }
final_distance() { tail -n 1 "$work/runs/point2d/progress.csv" | cut -d, -f4; }
env_steps_in_csv() { tail -n 1 "$work/runs/point2d/progress.csv" 2>/dev/null | cut -d, -f1; }
wait_for_steps() {  # wait until the learner has evaluated at >= $1 env steps (timeout 60 s)
  for _ in $(seq 600); do
    local s; s=$(env_steps_in_csv); [[ $s =~ ^[0-9]+$ ]] && ((s >= $1)) && return 0; sleep 0.1
  done
  fail "learner never reached $1 env steps"
}

wait_for_log() {  # wait until log $1 has the text $2 (timeout 60 s)
  for _ in $(seq 600); do grep -qF "$2" "$1" 2>/dev/null && return 0; sleep 0.1; done
  fail "$1 never said: $2"
}
wait_for_count() {  # wait until log $1 has at least $3 lines with the text $2 (timeout 60 s)
  for _ in $(seq 600); do
    local n; n=$(grep -cF "$2" "$1" 2>/dev/null); ((${n:-0} >= $3)) && return 0; sleep 0.1
  done
  fail "$1 never said (again): $2"
}
# until every actor's own stats (tdm-monitor) show the counter $1 above 0 (timeout 60 s)
wait_for_actor_counters() {
  for _ in $(seq 120); do
    local table; table=$("$build/apps/tdm-monitor" --once --lcm-url "$url" --run-id point2d --key "$work/run.key" 2>/dev/null)
    (($(grep -cE "actor-[012] .*$1=[1-9]" <<<"$table") == 3)) && return 0
    sleep 0.5
  done
  fail "not every actor counted $1 (tdm-monitor: $("$build/apps/tdm-monitor" --once --lcm-url "$url" --run-id point2d --key "$work/run.key" 2>&1 | tr '\n' ' ' | cut -c1-600))"
}
# a driver comes up e-stopped: the operator releases it, repeating until its status shows it
release_robot() {
  "$build/apps/tdm-estop" release --run-id point2d --robot-prefix "ARM$1_" --lcm-url "$url" \
    --robot-key "$work/robot.key" --wait-s 30 >> "estop.log" 2>&1 || fail "tdm-estop release of robot $1 failed"
}

[[ $case == planner || $case == model_based ]] && start_planner
if [[ $case == bridge ]]; then for i in 0 1 2; do start_robot_sim "$i"; done; fi
"$learner_bin" "${common[@]}" "${extra[@]}" > learner.log 2>&1 &
learner_pid=$!
for i in 0 1 2; do start_actor "$i"; done
if [[ $case == bridge ]]; then for i in 0 1 2; do release_robot "$i"; done; fi

if [[ $case == learn ]]; then
  # a second process with an actor id in use is refused, naming the running one
  wait_for_steps 500
  # the learner pauses while the duplicate checks, so the run cannot end before actor 1's stats
  # (1 Hz) reach it, however fast the machine; the actors go on publishing stats meanwhile
  kill -STOP "$learner_pid"
  timeout 30 "$actor_bin" "${common[@]}" "${extra[@]}" --actor-id 1 > duplicate.log 2>&1; drc=$?
  kill -CONT "$learner_pid"
  ((drc == 2)) || fail "a duplicate actor id exited $drc, expected 2"
  grep -q "in use in run point2d by another running process, actor-1" duplicate.log ||
    fail "the duplicate actor did not name the other process"
fi
if [[ $case == kill_actor ]]; then
  wait_for_steps 1000
  # actors 0 and 2 are paused until the learner has heard the restarted actor 1, so the run
  # cannot end before it rejoins however fast the machine is
  kill -STOP "$actor_pid_0" "$actor_pid_2"
  kill -9 "$actor_pid_1"
  wait "$actor_pid_1" 2>/dev/null
  echo "killed actor 1 at $(env_steps_in_csv) env steps (actors 0, 2 paused); restarting it"
  start_actor 1
  wait_for_log learner.log "actor 1 rejoined"
  kill -CONT "$actor_pid_0" "$actor_pid_2"
fi
if [[ $case == bad_messages ]]; then
  wait_for_steps 1000
  kill -STOP "$actor_pid_0" "$actor_pid_1" "$actor_pid_2"
  # 4802 = point2d policy params (7 -> 64 -> 64 -> 2). An outsider's (unsigned), then the same
  # signed with the run key (an insider's, or a buggy node's): the decoders must catch those
  "$build/tests/integration/tdm-inject" "$url" point2d 4802 || fail "injector failed"
  "$build/tests/integration/tdm-inject" "$url" point2d 4802 "$work/run.key" || fail "injector failed"
  # and well-formed, signed messages with values no honest node sends
  "$build/tests/integration/tdm-inject" "$url" point2d 4802 "$work/run.key" values || fail "injector (values) failed"
  # the actors pause until the learner has counted the last kinds injected, so the run cannot
  # end before it reads them, however fast the machine
  wait_for_log learner.log "(episode_too_long)"
  wait_for_log learner.log "(out_of_bounds)"
  kill -CONT "$actor_pid_0" "$actor_pid_1" "$actor_pid_2"
fi
if [[ $case == planner ]]; then
  wait_for_steps 1000
  kill -9 "$planner_pid"
  wait "$planner_pid" 2>/dev/null
  echo "killed the planner at $(env_steps_in_csv) env steps; restarting it once every actor timed out"
  wait_for_actor_counters plan_fallback_timeout  # each actor's own stats, however loaded the machine
  # the actors pause until the restarted planner holds weights, so the run cannot end before
  # it serves plans, however fast the machine
  kill -STOP "$actor_pid_0" "$actor_pid_1" "$actor_pid_2"
  mv planner.log planner-killed.log
  start_planner
  wait_for_log planner.log "ready: serving plans"
  kill -CONT "$actor_pid_0" "$actor_pid_1" "$actor_pid_2"
fi
if [[ $case == bridge ]]; then
  wait_for_steps 1000
  # actors 0 and 2 pause while robot 1 is down, so the run cannot end before actor 1 has
  # waited for it, however fast the machine
  kill -STOP "$actor_pid_0" "$actor_pid_2"
  waits_before=$(grep -cF "waits for its env" actor-1.log)
  kill -9 "$robot_sim_pid_1"
  wait "$robot_sim_pid_1" 2>/dev/null
  echo "killed robot-sim 1 at $(env_steps_in_csv) env steps; restarting it once actor 1 waits"
  # a new line, not one from start-up (the driver may have been released after actor 1's first reset)
  wait_for_count actor-1.log "waits for its env" $((waits_before + 1))
  start_robot_sim 1
  # the restarted driver comes up e-stopped: actor 1 goes on only after the operator's release
  release_robot 1
  # an operator's e-stop on robot 2, with actors 0 and 1 paused: its bridge stops and waits,
  # then resets and goes on after the release
  kill -STOP "$actor_pid_1"
  kill -CONT "$actor_pid_2"
  # an outsider's forged release first: it must not count
  "$build/apps/tdm-estop" release --run-id point2d --robot-prefix ARM2_ --lcm-url "$url" --insecure \
    > /dev/null || fail "tdm-estop (unsigned) failed"
  "$build/apps/tdm-estop" engage --run-id point2d --robot-prefix ARM2_ --lcm-url "$url" --reason test \
    --robot-key "$work/robot.key" --wait-s 30 > /dev/null || fail "tdm-estop engage failed"
  wait_for_log actor-2.log "e-stop engaged by tdm-estop: test"
  release_robot 2
  wait_for_log actor-2.log "e-stop released by tdm-estop"
  kill -CONT "$actor_pid_0" "$actor_pid_1"
fi
if [[ $case == kill_learner ]]; then
  wait_for_steps 2000
  [[ -f runs/point2d/checkpoint.pb ]] || fail "no checkpoint before the kill"
  kill -9 "$learner_pid"
  wait "$learner_pid" 2>/dev/null
  echo "killed the learner at $(env_steps_in_csv) env steps; resuming"
  "$learner_bin" "${common[@]}" "${extra[@]}" --resume >> learner.log 2>&1 &
  learner_pid=$!
fi

# the learner ends the run; actors hear the stop and exit 0
timeout 120 bash -c "while kill -0 $learner_pid 2>/dev/null; do sleep 0.2; done" || fail "learner did not finish in time"
wait "$learner_pid"; rc=$?
((rc == 0)) || fail "learner exit code $rc"
for i in 0 1 2; do
  pid_var=actor_pid_$i
  timeout 20 bash -c "while kill -0 ${!pid_var} 2>/dev/null; do sleep 0.2; done" || fail "actor $i did not stop"
  wait "${!pid_var}"; arc=$?
  ((arc == 0)) || fail "actor $i exit code $arc"
done

grep -q "done: " learner.log || fail "learner never reported done"
d=$(final_distance)
awk -v d="$d" 'BEGIN { exit !(d < 0.09) }' || fail "final distance $d, expected < 0.09"
case $case in
  kill_actor)
    grep -q "actor 1 rejoined" learner.log || fail "the restarted actor was not recognised"
    ;;
  kill_learner)
    grep -q "resumed from" learner.log || fail "the learner did not resume"
    grep -qE "updates, [1-9][0-9]* transitions of replay restored" learner.log || fail "the replay snapshot was not restored"
    # the resumed learner continued the run: its last evaluation is at the full budget
    s=$(env_steps_in_csv); ((s >= 6000)) || fail "resumed run ended at $s env steps"
    ;;
  planner)
    kill -TERM "$planner_pid"; wait "$planner_pid" 2>/dev/null
    # the restarted planner answered (weights re-announced to it), and nothing it got was bad
    grep -qE "planner exits: [1-9][0-9]* requests; replies ok [1-9]" planner.log || fail "the restarted planner answered nothing"
    grep -q "invalid 0" planner.log || fail "the planner saw invalid requests"
    for i in 0 1 2; do
      grep -qE "planner: [1-9][0-9]* planned steps" "actor-$i.log" || fail "actor $i never acted on a plan"
      grep -qE "fallbacks [1-9][0-9]* \(timeout [1-9]" "actor-$i.log" || fail "actor $i did not count the planner's absence"
    done
    ;;
  model_based)
    kill -TERM "$planner_pid"; wait "$planner_pid" 2>/dev/null
    grep -q "dynamics model normalisation from the first 20 episodes" learner.log || fail "no normalisation"
    grep -qE "planner exits: [1-9][0-9]* requests; replies ok [1-9]" planner.log || fail "the planner answered nothing"
    for i in 0 1 2; do
      grep -qE "planner: [1-9][0-9]* planned steps" "actor-$i.log" || fail "actor $i never acted on a model-based plan"
    done
    ;;
  bridge)
    grep -qE "actor 1 robot_status_timeouts: [1-9]" actor-1.log || fail "actor 1 did not count the robot's absence"
    grep -q "waits for its env" actor-1.log || fail "actor 1 did not wait for its robot"
    grep -q "e-stop engaged by tdm-estop: test" actor-2.log || fail "bridge 2 did not hear the e-stop"
    grep -q "e-stop released by tdm-estop" robot-sim-2.log || fail "robot-sim 2 did not hear the release"
    grep -q "dropped on ARM2_ROBOT_ESTOP (auth_missing)" robot-sim-2.log || fail "robot-sim 2 did not drop the forged release"
    for i in 0 1 2; do
      grep -qE "actor $i robot_commands: [1-9]" "actor-$i.log" || fail "actor $i sent no robot command"
      # in lock-step a tick is a command, so an older-command status is a heartbeat that crossed
      # the next command (the actor waited on its budget past the heartbeat period): a few
      # under load, never a steady share
      cmds=$(grep -oE "actor $i robot_commands: [0-9]+" "actor-$i.log" | tail -1 | grep -oE "[0-9]+$")
      missed=$(grep -oE "actor $i robot_missed_ticks: [0-9]+" "actor-$i.log" | tail -1 | grep -oE "[0-9]+$")
      ((missed * 100 <= cmds || missed <= 2)) || fail "actor $i missed $missed of $cmds control ticks in lock-step"
    done
    for i in 0 1 2; do pid_var=robot_sim_pid_$i; kill -TERM "${!pid_var}" 2>/dev/null; done
    for i in 0 1 2; do pid_var=robot_sim_pid_$i; wait "${!pid_var}" 2>/dev/null; done
    grep -qE "commands applied" robot-sim-1.log || fail "robot-sim 1 did not report"
    ;;
  bad_messages)
    grep -q "dropped on TDM_TRANSITIONS (auth_missing)" learner.log || fail "learner did not count the unsigned batches"
    for i in 0 1 2; do
      grep -q "dropped on TDM_WEIGHTS (auth_missing)" "actor-$i.log" || fail "actor $i did not count unsigned weights"
    done
    for reason in run_id decode_failed dims non_finite; do
      grep -q "dropped on TDM_TRANSITIONS ($reason)" learner.log || fail "learner did not count a $reason drop"
    done
    grep -q "TDM_TRANSITIONS/auth_missing=4 TDM_TRANSITIONS/decode_failed=1 TDM_TRANSITIONS/dims=1 TDM_TRANSITIONS/episode_too_long=1 TDM_TRANSITIONS/non_finite=1 TDM_TRANSITIONS/out_of_bounds=1 TDM_TRANSITIONS/run_id=1" learner.log ||
      fail "learner stats do not show exactly the drops injected"
    # the insider's values: none latched, each counted where it landed
    for i in 0 1 2; do
      for reason in "TDM_CONTROL (implausible_budget)" "TDM_WEIGHTS (implausible_incarnation)" "TDM_WEIGHTS (non_finite)"; do
        grep -qF "dropped on $reason" "actor-$i.log" || fail "actor $i did not count $reason"
      done
    done
    resent=$(grep -oE "actor 0 exits: .* ([0-9]+) re-sent" actor-0.log | grep -oE "[0-9]+ re-sent" | grep -oE "^[0-9]+")
    ((resent <= 256)) || fail "actor 0 re-sent $resent batches for one request (expected one pass over its 256-batch ring)"
    for i in 0 1 2; do
      grep -q "dropped on TDM_WEIGHTS (stale_incarnation)" "actor-$i.log" || fail "actor $i did not count the stale weights"
    done
    ;;
esac
echo "PASS ($case): final distance $d; $(grep -c 'rejoined' learner.log) rejoin(s); learner drops: $(grep -o 'drops [^|]*$' learner.log | tail -1)"
