#!/usr/bin/env bash
# Launches a distributed run across processes on this host: one tdm-learner, N tdm-actor
# processes and, when asked (--planners, or the config's control.use_planner_service), M
# tdm-planner services, over LCM udpm (optionally lcm-logger recording every channel).
# --bridge makes the actors hardware bridges (robot.use_bridge): actor i drives the robot on
# <prefix><i>_ROBOT_* (prefix ARM by default); --robot-sim also starts one tdm-robot-sim per
# actor there (lock-step, or real time with --robot-rate HZ). Without --robot-sim, start your
# robots' drivers on those channels (e.g. a real arm's LCM driver) before or after. Drivers
# come up e-stopped: launch.sh releases the tdm-robot-sims it started, once, at start (a sim
# restarted after a crash stays stopped until you release it with tdm-estop); release your
# own drivers yourself.
# A crashed planner is restarted like an actor (actors fall back to their policy meanwhile).
# Each node logs to <logs>/<node>.log; a crashed actor is restarted (new incarnation, the
# learner discards its partial episode); Ctrl-C or SIGTERM stops everything cleanly (the
# learner writes a checkpoint first), in the foreground or the background (`launch.sh ... &`
# from a script too: it restores SIGINT, which bash ignores in background jobs of scripts).
# Resume a stopped run with --resume. A run folder that holds a run is refused (exit 2)
# unless given --resume or --overwrite (the old folder is moved aside to <folder>.<n>).
# Every message is signed with the run key (and the robot channels with the robot key):
# --key FILE / --robot-key FILE, else <logs>/run.key and <logs>/robot.key, made here
# (tdm-keygen, mode 600). Only the learner gets the run key: actors and robot sims get
# <logs>/actor.key, planners <logs>/planner.key, role key files derived from it (tdm-keygen
# --role), which sign only their role's messages. Give nodes on other hosts those files.
#
# A node that exits with code 2 (its config or command line refused) is not restarted: the
# launch stops and exits 2. --config may be given several times (an algorithm overlay on a
# task file, deploy/configs/algorithms/); the resolved config decides whether planners start.
#
#   deploy/launch.sh --config deploy/configs/point2d.pbtxt [--config OVERLAY]... [--actors 3] [--planners 1] [--url URL]
#                    [--record] [--resume | --overwrite] [--logs DIR] [--set field=value ...]
#                    [--key FILE] [--robot-key FILE]
#                    [--bridge [--robot-sim] [--robot-rate HZ] [--robot-prefix ARM]]
#
# Across hosts: use the same --url everywhere with ttl=1 (one LAN segment), e.g.
#   udpm://239.255.76.67:7667?ttl=1, and start tdm-actor on the other hosts by hand
#   (with --key and a copy of <logs>/actor.key; never the run key).
set -euo pipefail
# a script's background job starts with SIGINT ignored, and no trap can undo an ignore
# inherited at start: re-exec once with SIGINT at its default, so Ctrl-C / kill -INT stop
# the run cleanly however it was started
if [[ -z ${TDM_LAUNCH_SIGNALS:-} ]]; then
  TDM_LAUNCH_SIGNALS=1 exec env --default-signal=INT bash "$0" "$@"
fi
root=$(cd "$(dirname "$0")/.." && pwd)
bin=${BUILD_DIR:-$root/build}
# the binaries: the build's, else (the installed package) the ones on PATH
apps=$bin/apps
if [[ ! -x $apps/tdm-learner ]] && command -v tdm-learner > /dev/null; then apps=$(dirname "$(command -v tdm-learner)"); fi
configs=() actors=2 planners="" url="udpm://239.255.76.67:7667?ttl=0" record=0 resume=() logs="" sets=()
bridge=0 robot_sim=0 robot_rate="" robot_prefix=ARM key="" robot_key=""
while (($#)); do
  case $1 in
    --config) configs+=(--config "$2"); shift 2 ;;
    --actors) actors=$2; shift 2 ;;
    --planners) planners=$2; shift 2 ;;
    --url) url=$2; shift 2 ;;
    --record) record=1; shift ;;
    --resume) resume=(--resume); shift ;;
    --overwrite) resume=(--overwrite); shift ;;
    --logs) logs=$2; shift 2 ;;
    --set) sets+=(--set "$2"); shift 2 ;;
    --bridge) bridge=1; shift ;;
    --robot-sim) robot_sim=1; shift ;;
    --robot-rate) robot_rate=$2; shift 2 ;;
    --robot-prefix) robot_prefix=$2; shift 2 ;;
    --key) key=$2; shift 2 ;;
    --robot-key) robot_key=$2; shift 2 ;;
    -h|--help) sed -n '2,34p' "$0"; exit 0 ;;
    *) echo "launch.sh: unknown argument $1 (see --help)" >&2; exit 2 ;;
  esac
done
((${#configs[@]})) || { echo "launch.sh: --config is required" >&2; exit 2; }
if ((robot_sim && !bridge)); then echo "launch.sh: --robot-sim needs --bridge" >&2; exit 2; fi
if ((bridge)); then
  sets+=(--set "robot.use_bridge=true")
  [[ -n $robot_rate ]] && sets+=(--set "robot.sim_rate_hz=$robot_rate")
  ((robot_sim)) && { [[ -x $apps/tdm-robot-sim ]] || { echo "launch.sh: tdm-robot-sim not built" >&2; exit 1; }; }
fi
for b in tdm-learner tdm-actor; do
  [[ -x $apps/$b ]] || { echo "launch.sh: $b not built; run deploy/setup.sh" >&2; exit 1; }
done

# udpm needs a route for multicast; a host with only loopback has none
if [[ $url == udpm://* ]]; then
  group=${url#udpm://}; group=${group%%:*}
  if ! ip route get "$group" >/dev/null 2>&1; then
    cat >&2 <<MSG
launch.sh: this host has no route for multicast group $group, so LCM udpm cannot work.
Fix (loopback only, until reboot):   sudo ip route add 224.0.0.0/4 dev lo
Or run everything in one process:    $apps/tdm-run ${configs[*]}
MSG
    exit 1
  fi
fi

# planners: as asked, else one when the actors explore through the service
# the resolved config (files, overlays and --set together), checked before any node starts
resolved=$("$apps/tdm-learner" "${configs[@]}" "${sets[@]}" --print-config) || exit 2
if [[ -z $planners ]]; then
  planners=0
  # evaluation never uses the service, so any use_planner_service: true is control's
  if grep -qE '^\s*use_planner_service:\s*true' <<<"$resolved"; then
    planners=1
  fi
fi
((planners == 0)) || [[ -x $apps/tdm-planner ]] || { echo "launch.sh: tdm-planner not built" >&2; exit 1; }
# several planners: actor i asks planner-(i % N), so each request is planned once
((planners > 1)) && sets+=(--set "control.num_planners=$planners")

# logs under the source tree's runs/, or (the installed package) under ./runs
runs_root=$root/runs
[[ -d $root/deploy/configs ]] || runs_root=$PWD/runs
logs=${logs:-$runs_root/launch-$(date +%Y%m%d-%H%M%S)}
mkdir -p "$logs"
# the run's keys: given, or made once in the log folder (kept for --resume with --logs)
make_key() { [[ -f $1 ]] || "$apps/tdm-keygen" "$1" > /dev/null || { echo "launch.sh: cannot make key $1" >&2; exit 1; }; }
if [[ -z $key ]]; then key=$logs/run.key; make_key "$key"; fi
# each role's key file, derived from the run key (the same run key gives the same files)
make_role_key() {
  [[ -f $2 ]] || "$apps/tdm-keygen" --role "$1" --from "$key" "$2" > /dev/null ||
    { echo "launch.sh: cannot derive the $1 key $2 from $key" >&2; exit 1; }
}
actor_key=$logs/actor.key planner_key=$logs/planner.key
make_role_key actor "$actor_key"
make_role_key planner "$planner_key"
robot_key_args=()
if ((bridge)); then
  if [[ -z $robot_key ]]; then robot_key=$logs/robot.key; make_key "$robot_key"; fi
  robot_key_args=(--robot-key "$robot_key")
fi
robots=""
((bridge)) && robots=" through robot bridges on ${robot_prefix}<i>_ROBOT_*"
((robot_sim)) && robots="$robots with $actors tdm-robot-sim"
echo "launch.sh: learner + $actors actor(s)$robots + $planners planner(s) on $url; logs in $logs; run key $key"
pids=()
stopping=0
cleanup() {
  stopping=1
  echo "launch.sh: stopping (learner first, so it can write its checkpoint)"
  [[ -n ${learner_pid:-} ]] && kill -TERM "$learner_pid" 2>/dev/null || true
  wait "${learner_pid:-}" 2>/dev/null || true
  for p in "${pids[@]}"; do kill -TERM "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
}
trap 'cleanup; [[ -e $logs/refused ]] && exit 2; exit 130' INT
trap 'cleanup; [[ -e $logs/refused ]] && exit 2; exit 143' TERM

if ((record)); then
  lcm-logger --lcm-url="$url" "$logs/run.lcmlog" > "$logs/lcm-logger.log" 2>&1 &
  pids+=($!)
fi
"$apps/tdm-learner" "${configs[@]}" --lcm-url "$url" --key "$key" "${resume[@]}" "${sets[@]}" \
  > "$logs/learner.log" 2>&1 &
learner_pid=$!
# supervise NAME CMD...: run CMD, restart it 1 s after a crash; exit 0 means the run is over
supervise() {
  local name=$1; shift
  trap 'kill -TERM $child 2>/dev/null; exit 0' TERM
  while :; do
    "$@" >> "$logs/$name.log" 2>&1 &
    child=$!
    rc=0; wait "$child" || rc=$?
    ((rc == 0)) && break
    if ((rc == 2)); then
      # a bad config or command line: a restart would fail the same way
      echo "$(date +%T) $name exited with code 2 (its config or command line was refused; see $logs/$name.log):" \
        "stopping the launch" | tee -a "$logs/$name.log" "$logs/refused" >&2
      kill -INT $$
      exit 2
    fi
    echo "$(date +%T) $name exited with code $rc; restarting in 1 s" | tee -a "$logs/$name.log" >&2
    sleep 1
  done
}
for ((i = 0; i < planners; i++)); do
  supervise "planner-$i" "$apps/tdm-planner" "${configs[@]}" --lcm-url "$url" --key "$planner_key" --planner-id "$i" \
    "${sets[@]}" &
  pids+=($!)
done
for ((i = 0; i < actors; i++)); do
  robot_args=()
  if ((bridge)); then
    robot_args=(--robot-prefix "${robot_prefix}${i}_")
    if ((robot_sim)); then
      supervise "robot-sim-$i" "$apps/tdm-robot-sim" "${configs[@]}" --lcm-url "$url" \
        --key "$actor_key" "${robot_key_args[@]}" \
        --robot-prefix "${robot_prefix}${i}_" --sender "robot-sim-$i" "${sets[@]}" &
      pids+=($!)
    fi
  fi
  supervise "actor-$i" "$apps/tdm-actor" "${configs[@]}" --lcm-url "$url" --key "$actor_key" --actor-id "$i" \
    "${robot_key_args[@]}" \
    "${robot_args[@]}" "${sets[@]}" &
  pids+=($!)
done

if ((robot_sim)); then
  run_id=$(awk '/^run \{/ { in_run = 1 } in_run && /^  name:/ { gsub(/"/, "", $2); print $2; exit }' <<<"$resolved")
  # a driver comes up e-stopped (tdm-robot-sim does, as a real arm should): release the ones
  # started here once each listens. One that crashes and is restarted stays stopped until the
  # operator releases it.
  for ((i = 0; i < actors; i++)); do
    "$apps/tdm-estop" release --run-id "$run_id" --robot-prefix "${robot_prefix}${i}_" --lcm-url "$url" \
      "${robot_key_args[@]}" --reason "launch.sh start" --wait-s 60 >> "$logs/estop.log" 2>&1 &
    pids+=($!)
  done
  echo "launch.sh: robots come up e-stopped; released once at start. Stop or release robot <i>:" \
    "$apps/tdm-estop engage|release --run-id $run_id --robot-prefix ${robot_prefix}<i>_ --robot-key $robot_key --lcm-url '$url'"
fi

# the learner's progress (share of the budget, rate, time left) every 10 s, as plain lines
(
  trap 'exit 0' TERM
  while sleep 10; do
    line=$(grep -a "env steps [0-9]*/" "$logs/learner.log" 2>/dev/null | tail -n 1)
    [[ -n $line ]] && echo "launch.sh: ${line#*\] \[t*\] }"
  done
) &
pids+=($!)

rc=0; wait "$learner_pid" || rc=$?
learner_pid=""
((rc == 2)) && echo "launch.sh: the learner refused to start: $(tail -n 1 "$logs/learner.log")" >&2
((stopping)) || echo "launch.sh: learner finished (exit $rc)"
for p in "${pids[@]}"; do kill -TERM "$p" 2>/dev/null || true; done
wait 2>/dev/null || true
exit "$rc"
