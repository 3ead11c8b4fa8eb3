#!/usr/bin/env bash
# The wheel the build makes installs offline into a fresh venv (numpy from the system) and
# works from outside the build tree: a task steps, and a Bus round-trips a signed message.
#   wheel_test.sh BUILD_DIR
set -uo pipefail
build=$1
fail() { echo "FAIL (wheel): $*"; exit 1; }
wheels=("$build"/python/dist/tdm-*.whl)
[[ -f ${wheels[0]} ]] || fail "no wheel under $build/python/dist (the tdm_wheel target makes it)"
/usr/bin/python3 -c "import ensurepip" 2>/dev/null || { echo "SKIP (wheel): python3-venv is not installed (deploy/setup.sh installs it)"; exit 0; }
work=$(mktemp -d /tmp/tdm_wheel_XXXX)
trap 'rm -rf "$work"' EXIT
# Debian's python3 (the one the wheel is built for), numpy from the system
/usr/bin/python3 -m venv --system-site-packages "$work/venv" || fail "python3 -m venv failed"
"$work/venv/bin/pip" install --no-index --disable-pip-version-check -q "${wheels[0]}" > "$work/pip.log" 2>&1 ||
  fail "pip install of ${wheels[0]} failed: $(tail -n 5 "$work/pip.log")"
"$build/apps/tdm-keygen" "$work/run.key" > /dev/null || fail "tdm-keygen failed"
cd "$work" || exit 1
out=$(env -u PYTHONPATH "$work/venv/bin/python" - "$work/run.key" <<'PY' 2>&1
import sys, tdm
assert "/venv/" in tdm.__file__, tdm.__file__
env = tdm.make_env("point2d")
obs, info = env.reset(seed=1)
obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
bus = tdm.Bus("memq://", key=sys.argv[1])
got = []
bus.subscribe("TDM_C.*", lambda c, d: got.append(c))
m = tdm.lcmtypes.lcmt_learner_control()
m.run_id, m.sender = "r", "learner"
bus.publish("TDM_CONTROL", m.encode())
while bus.handle_timeout(20) > 0:
    pass
assert got == ["TDM_CONTROL"], got
print("ok", tdm.__version__, tdm.__file__, info["distance"])
PY
) || fail "the installed package does not work: $out"
[[ $out == ok* ]] || fail "unexpected output: $out"
echo "PASS (wheel): $(basename "${wheels[0]}") installed offline into a venv; $out"
