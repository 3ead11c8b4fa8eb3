#!/usr/bin/env bash
# Two "hosts" as network namespaces joined by a veth pair (10.77.0.1 <-> 10.77.0.2), each with
# its own multicast route: the learner in one, the actors in the other, over udpm.
#   ttl1: the URL says ttl=1, so the datagrams cross: the run learns point2d (< 0.09) and ends.
#   ttl0: the URL says ttl=0 (LCM's default), so nothing leaves a host: neither side hears the
#         other, and both say so within seconds, naming the URL and the ttl (they used to wait
#         silently for ever).
# Needs root and `ip netns` (CI has both); elsewhere it skips, saying why.
#   multihost_test.sh BUILD_DIR SOURCE_DIR
set -uo pipefail
build=$(cd "$1" && pwd) src=$(cd "$2" && pwd)
if [[ $(id -u) -ne 0 ]]; then echo "SKIP (multihost): needs root for network namespaces"; exit 0; fi
if ! ip netns list > /dev/null 2>&1; then echo "SKIP (multihost): ip netns is not available"; exit 0; fi
tag=$$
a=tdm_a_$tag b=tdm_b_$tag
work=$(mktemp -d /tmp/tdm_multihost_XXXX)
cleanup() { { kill -9 $(jobs -p); wait; } 2>/dev/null; ip netns del "$a" 2>/dev/null; ip netns del "$b" 2>/dev/null; rm -rf "$work"; }
trap cleanup EXIT
fail() { echo "FAIL (multihost): $*"; for f in "$work"/*.log; do echo "--- $f"; tail -n 12 "$f"; done; exit 1; }

ip netns add "$a" && ip netns add "$b" || { echo "SKIP (multihost): cannot create network namespaces here"; exit 0; }
ip link add "va$tag" type veth peer name "vb$tag" || { echo "SKIP (multihost): cannot create a veth pair here"; exit 0; }
ip link set "va$tag" netns "$a" && ip link set "vb$tag" netns "$b" || fail "moving the veth ends failed"
ip -n "$a" addr add 10.77.0.1/24 dev "va$tag" && ip -n "$b" addr add 10.77.0.2/24 dev "vb$tag" || fail "addresses"
for ns in "$a" "$b"; do ip -n "$ns" link set lo up; done
ip -n "$a" link set "va$tag" up && ip -n "$b" link set "vb$tag" up || fail "links up"
ip -n "$a" route add 224.0.0.0/4 dev "va$tag" && ip -n "$b" route add 224.0.0.0/4 dev "vb$tag" || fail "multicast routes"

"$build/apps/tdm-keygen" "$work/run.key" > /dev/null || fail "tdm-keygen failed"
config=$src/deploy/configs/point2d.pbtxt
run_case() {  # CASE URL
  local case=$1 url=$2
  local common=(--config "$config" --lcm-url "$url" --key "$work/run.key" --set run.output_dir="$work/runs_$case")
  ip netns exec "$a" "$build/apps/tdm-learner" "${common[@]}" > "$work/$case-learner.log" 2>&1 &
  learner=$!
  actors=()
  for i in 0 1; do
    ip netns exec "$b" "$build/apps/tdm-actor" "${common[@]}" --actor-id "$i" > "$work/$case-actor-$i.log" 2>&1 &
    actors+=($!)
  done
}

# ttl=1: a run across the two hosts
run_case ttl1 "udpm://239.255.76.67:7702?ttl=1"
timeout 120 bash -c "while kill -0 $learner 2>/dev/null; do sleep 0.2; done" || fail "ttl1: the learner did not finish"
wait "$learner" || fail "ttl1: the learner failed"
for pid in "${actors[@]}"; do
  timeout 20 bash -c "while kill -0 $pid 2>/dev/null; do sleep 0.2; done" || fail "ttl1: an actor did not stop"
done
d=$(tail -n 1 "$work/runs_ttl1/point2d/progress.csv" | cut -d, -f4)
awk -v d="$d" 'BEGIN { exit !(d < 0.09) }' || fail "ttl1: final distance $d, expected < 0.09"
grep -q "actor 1 joined" "$work/ttl1-learner.log" || fail "ttl1: the learner did not hear actor 1 from the other host"

# ttl=0: the same, but nothing leaves a host
run_case ttl0 "udpm://239.255.76.67:7703?ttl=0"
hint="ttl=1 or more (ttl=0 stays on this host)"
for _ in $(seq 600); do  # the hint comes 5 s after start; a loaded machine starts slower (60 s guard)
  grep -q "$hint" "$work/ttl0-learner.log" && grep -q "$hint" "$work/ttl0-actor-0.log" && break
  sleep 0.1
done
grep -q "no actors heard in 5 s on udpm://239.255.76.67:7703?ttl=0" "$work/ttl0-learner.log" ||
  fail "ttl0: the learner did not say it hears no actors on its URL"
grep -q "no learner heard in 5 s on udpm://239.255.76.67:7703?ttl=0" "$work/ttl0-actor-0.log" ||
  fail "ttl0: actor 0 did not say it hears no learner on its URL"
grep -q "$hint" "$work/ttl0-actor-0.log" || fail "ttl0: the actor's hint does not name the ttl"
echo "PASS (multihost): ttl=1 across namespaces learned point2d to $d; ttl=0 was named by both sides"
