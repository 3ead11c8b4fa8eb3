#!/usr/bin/env bash
# A run through LCM's TCP provider (tcpq://), as on Wi-Fi, routed networks or containers that
# drop multicast: LCM's TCP service (Java, Debian's liblcm-java) relays every message; the
# learner and two actors reach it at tcpq://127.0.0.1:PORT, sign as ever, and learn point2d
# (< 0.09). Also builds the lcm-spy types jar the way a monitoring laptop would
# (deploy/lcmtypes-jar.sh, no CMake). Skips, saying why, without java or lcm.jar.
#   tcpq_test.sh BUILD_DIR SOURCE_DIR
set -uo pipefail
build=$(cd "$1" && pwd) src=$(cd "$2" && pwd)
lcm_jar=/usr/share/java/lcm.jar
if ! command -v java > /dev/null || [[ ! -f $lcm_jar ]]; then
  echo "SKIP (tcpq): needs java and $lcm_jar (apt-get install default-jdk-headless liblcm-java)"; exit 0
fi
work=$(mktemp -d /tmp/tdm_tcpq_XXXX)
trap '{ kill -9 $(jobs -p); wait; } 2>/dev/null; rm -rf "$work"' EXIT
fail() { echo "FAIL (tcpq): $*"; for f in "$work"/*.log; do echo "--- $f"; tail -n 12 "$f"; done; exit 1; }
cd "$work"

"$src/deploy/lcmtypes-jar.sh" "$work/types.jar" > jar.log 2>&1 || fail "lcmtypes-jar.sh failed"
grep -q "(9 types)" jar.log || fail "the types jar does not hold the 9 message types"

port=7731
java -cp "$lcm_jar" lcm.lcm.TCPService "$port" > service.log 2>&1 &
for _ in $(seq 600); do (exec 3<> "/dev/tcp/127.0.0.1/$port") 2> /dev/null && break; kill -0 $! 2>/dev/null || break; sleep 0.1; done  # 60 s: a JVM starts slowly on a loaded machine
(exec 3<> "/dev/tcp/127.0.0.1/$port") 2> /dev/null || fail "LCM's TCP service did not listen on $port"

"$build/apps/tdm-keygen" run.key > /dev/null || fail "tdm-keygen failed"
common=(--config "$src/deploy/configs/point2d.pbtxt" --lcm-url "tcpq://127.0.0.1:$port" --key run.key
  --set run.output_dir="$work/runs")
"$build/apps/tdm-learner" "${common[@]}" > learner.log 2>&1 &
learner=$!
for i in 0 1; do "$build/apps/tdm-actor" "${common[@]}" --actor-id "$i" > "actor-$i.log" 2>&1 & done
timeout 120 bash -c "while kill -0 $learner 2>/dev/null; do sleep 0.2; done" || fail "the learner did not finish"
wait "$learner" || fail "the learner failed"
d=$(tail -n 1 runs/point2d/progress.csv | cut -d, -f4)
awk -v d="$d" 'BEGIN { exit !(d < 0.09) }' || fail "final distance $d, expected < 0.09"
grep -q "drops none" learner.log || fail "the learner counted drops over tcpq"
echo "PASS (tcpq): point2d over tcpq://127.0.0.1:$port learned to $d; the types jar built without CMake"
