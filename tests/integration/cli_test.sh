#!/usr/bin/env bash
# Every binary answers --help (stdout, exit 0) and --version (exit 0, the project version),
# and names a bad flag with exit 2. A node given no key and no --insecure refuses to start
# (exit 2) and says what to pass.
#   cli_test.sh BUILD_DIR
set -uo pipefail
build=$1
fail() { echo "FAIL (cli): $*"; exit 1; }
for b in apps/tdm-learner apps/tdm-run apps/tdm-train apps/tdm-actor \
         apps/tdm-planner apps/tdm-eval apps/tdm-robot-sim apps/tdm-estop \
         apps/tdm-monitor apps/tdm-keygen; do
  name=$(basename "$b")
  out=$("$build/$b" --help 2>/dev/null); rc=$?
  ((rc == 0)) || fail "$name --help exited $rc"
  [[ $out == *usage* || $out == *Usage* || $out == *"--"* ]] || fail "$name --help printed no usage on stdout"
  out=$("$build/$b" --version 2>&1); rc=$?
  ((rc == 0)) || fail "$name --version exited $rc"
  [[ $out =~ ^$name\ [0-9]+\.[0-9]+\.[0-9]+ ]] || fail "$name --version printed '$out'"
  err=$("$build/$b" --no-such-flag 2>&1 >/dev/null); rc=$?
  ((rc == 2)) || fail "$name with a bad flag exited $rc, expected 2"
  [[ $err == *no-such-flag* ]] || fail "$name did not name the bad flag: $err"
done
err=$("$build/apps/tdm-learner" --config "$(dirname "$0")/../../deploy/configs/point2d.pbtxt" 2>&1); rc=$?
((rc == 2)) || fail "tdm-learner without a key exited $rc, expected 2"
[[ $err == *"--key"*"--insecure"* ]] || fail "tdm-learner without a key did not say what to pass: $err"
# numbers are read whole: "abc" and "5x" are errors naming the flag, not 0 and 5
for bad in "--episodes abc" "--episodes 5x" "--threads 3" "--budget-ms -1"; do
  # shellcheck disable=SC2086
  err=$("$build/apps/tdm-eval" --run /nonexistent $bad 2>&1); rc=$?
  ((rc == 2)) || fail "tdm-eval $bad exited $rc, expected 2"
  [[ $err == *"${bad%% *}"* ]] || fail "tdm-eval $bad did not name the flag: $err"
done
# an actor with no learner (memq: none can be there) waits --learner-timeout-s, then exits 1 saying why
err=$(timeout 60 "$build/apps/tdm-actor" --config "$(dirname "$0")/../../deploy/configs/point2d.pbtxt" --insecure \
  --lcm-url memq:// --learner-timeout-s 1 2>&1); rc=$?
((rc == 1)) || fail "tdm-actor with no learner and --learner-timeout-s 1 exited $rc, expected 1: $err"
[[ $err == *"no learner heard for"*"its run may be over"* ]] || fail "tdm-actor did not say it heard no learner: $err"
echo "PASS (cli)"
