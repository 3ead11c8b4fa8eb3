#!/usr/bin/env bash
# The hardware bridge's real-time control loop on this machine (bench/RESULTS.md section 8):
# tdm-robot-sim at RATE Hz (real time, reacher7dof's arm) in one process, the bridge with the
# reacher policy in another (tdm_robot_loop_bench), over LCM udpm on loopback, for SECONDS.
# Prints the bridge's view (period, jitter, reaction, missed ticks) and the driver's (tick
# lateness, command latency, overruns).
#   bench/run_robot_loop_bench.sh [BUILD_DIR] [RATE] [SECONDS]
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-$root/build} rate=${2:-100} seconds=${3:-60}
url="udpm://239.255.76.67:7698?ttl=0"
log=$(mktemp /tmp/tdm_robot_sim_XXXX.log)
"$build/apps/tdm-robot-sim" --config "$root/deploy/configs/reacher7dof.pbtxt" --lcm-url "$url" \
  --run-id robot-loop --set robot.sim_rate_hz="$rate" --duration-s $((seconds + 3)) > "$log" 2>&1 &
sim=$!
sleep 1
"$build/bench/tdm_robot_loop_bench" --lcm-url "$url" --rate-hz "$rate" --seconds "$seconds"
wait "$sim"
echo "driver: $(grep -o 'exits after.*' "$log")"
rm -f "$log"
