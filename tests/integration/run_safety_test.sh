#!/usr/bin/env bash
# Nothing a user does loses a run:
#  1. tdm-train, tdm-run and tdm-learner refuse a run folder that holds a run (exit 2, naming
#     the folder, --resume and --overwrite); --overwrite moves it aside to <folder>.1, .2, ...;
#     a --resume whose config differs from the checkpoint's is refused (exit 2, naming the line)
#  2. SIGTERM and SIGINT stop them with a checkpoint (exit 143 / 130), also when started in the
#     background by a script (SIGINT inherited ignored); --resume continues to the budget.
# Every wait is on an event (a progress row, a log line), never on a clock.
#   run_safety_test.sh BUILD_DIR SOURCE_DIR
set -uo pipefail
build=$1 src=$2
work=$(mktemp -d /tmp/tdm_run_safety_XXXX)
trap 'kill -9 $(jobs -p) 2>/dev/null; rm -rf "$work"' EXIT
fail() { echo "FAIL (run_safety): $*"; for f in "$work"/*.log; do echo "--- $f"; tail -n 8 "$f"; done; exit 1; }
config=$src/deploy/configs/point2d.pbtxt
train() { "$build/apps/tdm-train" --config "$config" --set run.output_dir="$work/runs" --log-level warn "$@"; }
rows() { if [[ -f $1 ]]; then echo $(($(wc -l < "$1") - 1)); else echo 0; fi; }
wait_rows() {  # FILE N: until progress.csv FILE has N rows (60 s)
  for _ in $(seq 600); do (($(rows "$1") >= $2)) && return 0; sleep 0.1; done
  fail "$1 never had $2 rows"
}

# --- 1. a second run with the same name
train --set run.name=twice > "$work/first.log" 2>&1 || fail "the first run failed"
before=$(md5sum < "$work/runs/twice/checkpoint.pb")
train --set run.name=twice > "$work/second.log" 2>&1; rc=$?
((rc == 2)) || fail "a second run into a folder holding one exited $rc, expected 2"
grep -q "run folder $work/runs/twice holds a run" "$work/second.log" || fail "the refusal does not name the folder"
grep -q -- "--resume" "$work/second.log" && grep -q -- "--overwrite" "$work/second.log" ||
  fail "the refusal does not name both choices"
[[ $(md5sum < "$work/runs/twice/checkpoint.pb") == "$before" ]] || fail "the refused run changed the checkpoint"
train --set run.name=twice --overwrite > "$work/overwrite.log" 2>&1 || fail "--overwrite failed"
[[ -f $work/runs/twice.1/checkpoint.pb ]] || fail "--overwrite did not keep the old run in twice.1"
[[ $(md5sum < "$work/runs/twice.1/checkpoint.pb") == "$before" ]] || fail "twice.1 is not the old run"
[[ -f $work/runs/twice/checkpoint.pb ]] || fail "the overwriting run left no checkpoint"
train --set run.name=twice --overwrite > "$work/overwrite2.log" 2>&1 || fail "a second --overwrite failed"
[[ -d $work/runs/twice.2 ]] || fail "a second --overwrite did not move the folder to twice.2"
train --set run.name=twice --overwrite --resume > /dev/null 2>&1; rc=$?
((rc == 2)) || fail "--resume with --overwrite exited $rc, expected 2"
for b in tdm-run tdm-learner; do
  "$build/apps/$b" --config "$config" --set run.output_dir="$work/runs" --set run.name=twice --insecure \
    --lcm-url memq:// > "$work/$b-refused.log" 2>&1; rc=$?
  ((rc == 2)) || fail "$b into a folder holding a run exited $rc, expected 2"
  grep -q "holds a run" "$work/$b-refused.log" || fail "$b did not say why it refused"
done
# a --resume whose config differs from the checkpoint's is a command that does not fit the folder:
# exit 2 from each binary, naming the line asked for and the checkpoint's; the run is left as it was
before=$(md5sum < "$work/runs/twice/checkpoint.pb")
for b in tdm-train tdm-run tdm-learner; do
  bus=(); [[ $b == tdm-train ]] || bus=(--insecure --lcm-url memq://)
  "$build/apps/$b" --config "$config" --set run.output_dir="$work/runs" --set run.name=twice \
    --set optim.batch_size=37 --resume "${bus[@]}" > "$work/$b-changed.log" 2>&1; rc=$?
  ((rc == 2)) || fail "$b --resume with a changed config exited $rc, expected 2: $(tail -n 2 "$work/$b-changed.log")"
  grep -q "the config differs from the checkpoint's .*'  batch_size: 37' (expected '  batch_size: " \
    "$work/$b-changed.log" || fail "$b did not name the changed line: $(tail -n 2 "$work/$b-changed.log")"
  [[ $(md5sum < "$work/runs/twice/checkpoint.pb") == "$before" ]] || fail "$b's refused resume changed the checkpoint"
done

# --- 2. SIGTERM / SIGINT: a checkpoint, exit 128 + signal, and --resume goes on
# a budget no run reaches: each is stopped by a signal once it has written a few rows
big=(--set run.env_steps=100000000 --set eval.every_env_steps=200)
stop_and_resume() {  # NAME SIGNAL CODE BACKGROUND_IGNORING_INT
  local name=$1 signal=$2 code=$3 ignore=$4 pid rc steps
  if ((ignore)); then  # as a script's background job: SIGINT ignored at start
    (trap '' INT; exec "$build/apps/tdm-train" --config "$config" --set run.output_dir="$work/runs" \
      --set run.name="$name" "${big[@]}" > "$work/$name.log" 2>&1) &
  else  # the binary itself is the job (a shell function would be a subshell around it)
    "$build/apps/tdm-train" --config "$config" --set run.output_dir="$work/runs" --set run.name="$name" "${big[@]}" \
      > "$work/$name.log" 2>&1 &
  fi
  pid=$!
  wait_rows "$work/runs/$name/progress.csv" 3
  kill -"$signal" "$pid"
  wait "$pid"; rc=$?
  ((rc == code)) || fail "tdm-train on SIG$signal exited $rc, expected $code"
  grep -q "checkpoint written" "$work/$name.log" || fail "tdm-train on SIG$signal did not say it wrote a checkpoint"
  steps=$(grep -oE "stopped at [0-9]+ env steps" "$work/$name.log" | grep -oE "[0-9]+")
  [[ $steps =~ ^[0-9]+$ ]] || fail "no stop line in $name.log"
  train --set run.name="$name" --set run.env_steps=$((steps + 300)) --set eval.every_env_steps=200 --resume \
    > "$work/$name-resume.log" 2>&1 || fail "--resume after SIG$signal failed"
  [[ $(tail -n 1 "$work/runs/$name/progress.csv" | cut -d, -f1) == $((steps + 300)) ]] ||
    fail "the resumed run did not reach its budget"
}
stop_and_resume term TERM 143 0
stop_and_resume int INT 130 0
stop_and_resume bg_int INT 130 1
# the embedded run and the learner node: checkpoint on SIGTERM, exit 143
for b in tdm-run tdm-learner; do
  "$build/apps/$b" --config "$config" --set run.output_dir="$work/runs" --set run.name="sig_$b" --insecure \
    --lcm-url memq:// "${big[@]}" > "$work/$b.log" 2>&1 &
  pid=$!
  if [[ $b == tdm-run ]]; then
    wait_rows "$work/runs/sig_$b/progress.csv" 3
  else  # no actor: it waits for data; stop it once it is up
    for _ in $(seq 600); do grep -q "learner up" "$work/$b.log" && break; sleep 0.1; done
  fi
  kill -TERM "$pid"
  wait "$pid"; rc=$?
  ((rc == 143)) || fail "$b on SIGTERM exited $rc, expected 143"
  [[ -f $work/runs/sig_$b/checkpoint.pb ]] || fail "$b on SIGTERM left no checkpoint"
done
echo "PASS (run_safety): folders holding runs refused or moved aside; SIGTERM / SIGINT checkpoint and resume"
