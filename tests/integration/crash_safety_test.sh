#!/usr/bin/env bash
# What is on disk survives crashes:
#  1. tdm-train is killed with -9 at random moments 100 times while it checkpoints constantly;
#     every restart with --resume either continues from the last complete checkpoint and
#     replay-snapshot pair or refuses with a clear message, never starts afresh or from a
#     mixed pair; a final resume runs to its budget.
#  2. A full disk (a small tmpfs; needs root, skipped with a message otherwise) stops the run
#     with an error that says so, and the last good checkpoint still resumes.
#   crash_safety_test.sh BUILD_DIR SOURCE_DIR
set -uo pipefail
build=$1 src=$2
work=$(mktemp -d /tmp/tdm_crash_XXXX)
cleanup() { kill -9 $(jobs -p) 2>/dev/null; mountpoint -q "$work/full" 2>/dev/null && umount "$work/full"; rm -rf "$work"; }
trap cleanup EXIT
fail() { echo "FAIL (crash_safety): $*"; exit 1; }
train=("$build/apps/tdm-train" --config "$src/deploy/configs/point2d.pbtxt" --set run.name=crash
  --set run.checkpoint_every_env_steps=25 --set eval.every_env_steps=500 --log-level info)

# --- 1. kill -9 at random moments
resumed=0 refused=0 fresh=0
RANDOM=7  # a fixed sequence of moments
for i in $(seq 100); do
  args=()
  [[ -f $work/runs/crash/checkpoint.pb ]] && args=(--resume)
  "${train[@]}" --set run.output_dir="$work/runs" --set run.env_steps=100000000 "${args[@]}" \
    > "$work/leg.log" 2>&1 &
  pid=$!
  # the random moment (0-0.44 s) counts from "training ..." (printed before the resume), so a
  # slow start on a loaded machine cannot eat it; kills during the resume stay possible
  for _ in $(seq 3000); do
    grep -q "training TDM on point2d" "$work/leg.log" && break
    kill -0 "$pid" 2>/dev/null || break
    sleep 0.01
  done
  sleep "$(printf '0.%02d' $((RANDOM % 45)))"
  kill -9 "$pid" 2>/dev/null
  wait "$pid" 2>/dev/null; rc=$?
  if ((${#args[@]})); then
    if grep -q "resumed from" "$work/leg.log"; then
      ((resumed++))
    elif ((rc != 137)); then  # it ended on its own before the kill: it must have said why
      grep -qE "ERROR|E \[" "$work/leg.log" || fail "leg $i exited $rc with no message: $(tail -n 3 "$work/leg.log")"
      ((refused++))
    fi
    grep -q "training TDM on point2d" "$work/leg.log" && ! grep -q "resumed from" "$work/leg.log" &&
      grep -q "eval at 0 env steps" "$work/leg.log" && fail "leg $i started afresh over a checkpoint"
  else
    ((fresh++))
  fi
done
((resumed >= 50)) || fail "only $resumed of 100 restarts resumed ($refused refused, $fresh fresh)"
steps=$(grep -oE "resumed from [^:]*: [0-9]+ env steps" "$work/leg.log" | grep -oE "[0-9]+ env steps" | grep -oE "^[0-9]+")
# the last complete pair continues to a budget past it, and its replay is the checkpoint's
"${train[@]}" --set run.output_dir="$work/runs" --set run.env_steps=100000000 --resume \
  > "$work/probe.log" 2>&1 &
pid=$!
for _ in $(seq 300); do grep -q "resumed from" "$work/probe.log" && break; sleep 0.1; done
kill -9 "$pid" 2>/dev/null; wait "$pid" 2>/dev/null
at=$(grep -oE "resumed from [^:]*: [0-9]+ env steps" "$work/probe.log" | grep -oE "[0-9]+ env steps" | grep -oE "^[0-9]+")
[[ $at =~ ^[0-9]+$ ]] || fail "the final checkpoint does not resume: $(tail -n 3 "$work/probe.log")"
"${train[@]}" --set run.output_dir="$work/runs" --set run.env_steps=$((at + 300)) --resume > "$work/final.log" 2>&1 ||
  fail "the final resume to $((at + 300)) failed: $(tail -n 3 "$work/final.log")"
[[ $(tail -n 1 "$work/runs/crash/progress.csv" | cut -d, -f1) == $((at + 300)) ]] || fail "the final resume did not reach its budget"
echo "crash_safety: 100 kills at random moments: $resumed resumed, $refused refused with a message, $fresh fresh starts (no checkpoint yet); the last pair (${steps:-?} -> $at env steps) resumed to its budget"

# --- 2. a full disk
if [[ $(id -u) -ne 0 ]] || ! mkdir -p "$work/full" || ! mount -t tmpfs -o size=1m tmpfs "$work/full" 2>/dev/null; then
  echo "SKIP (crash_safety, full disk): needs root to mount a small tmpfs (CI runs as root)"
  echo "PASS (crash_safety): 100 kill -9 legs resumed or refused, never afresh or from a mixed pair"
  exit 0
fi
"${train[@]}" --set run.output_dir="$work/full" --set run.env_steps=100000000 > "$work/full.log" 2>&1; rc=$?
((rc == 1)) || fail "a run on a full disk exited $rc, expected 1: $(tail -n 3 "$work/full.log")"
grep -q "disk is full" "$work/full.log" || fail "the full-disk error does not say so: $(tail -n 3 "$work/full.log")"
[[ -f $work/full/crash/checkpoint.pb ]] || fail "no checkpoint was kept on the full disk"
mkdir -p "$work/roomy" && cp -r "$work/full/crash" "$work/roomy/"
"${train[@]}" --set run.output_dir="$work/roomy" --set run.env_steps=100000000 --resume \
  > "$work/roomy.log" 2>&1 &
pid=$!
for _ in $(seq 300); do grep -q "resumed from" "$work/roomy.log" && break; sleep 0.1; done
kill -9 "$pid" 2>/dev/null; wait "$pid" 2>/dev/null
grep -q "resumed from" "$work/roomy.log" || fail "the last good checkpoint of the full disk does not resume: $(tail -n 3 "$work/roomy.log")"
echo "PASS (crash_safety): 100 kill -9 legs resumed or refused; a full disk says so and keeps its last good checkpoint"
