#!/bin/sh
# The bench binaries' command lines (bench/bench_flags.h), checked without running a benchmark:
#   bench/check_flags.sh BINARY FLAG BAD_VALUE
# --help exits 0 and lists FLAG; FLAG BAD_VALUE and an unknown flag each exit 2 with a
# message naming what was wrong.
set -u
bin=$1 flag=$2 bad=$3
name=$(basename "$bin")
fail() { echo "FAIL $name: $*"; exit 1; }

help=$("$bin" --help 2>&1) || fail "--help exited $?"
echo "$help" | grep -q -- "^  $flag VALUE" || fail "--help does not list $flag"

err=$("$bin" "$flag" "$bad" 2>&1 >/dev/null)
rc=$?
[ "$rc" -eq 2 ] || fail "$flag '$bad' exited $rc, expected 2"
echo "$err" | grep -q -- "$flag: '$bad'" || fail "$flag '$bad' was refused without naming it: $err"

err=$("$bin" --no-such-flag 1 2>&1 >/dev/null)
rc=$?
[ "$rc" -eq 2 ] || fail "an unknown flag exited $rc, expected 2"
echo "$err" | grep -q -- "--no-such-flag" || fail "an unknown flag was refused without naming it: $err"
echo "ok $name: --help, $flag '$bad' refused, unknown flag refused"
