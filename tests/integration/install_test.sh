#!/usr/bin/env bash
# The installed tdm, used as a user would from outside the source tree:
#  1. cmake --install into a fresh prefix;
#  2. another CMake project finds it (find_package(tdm)), links tdm::tdm_wire and talks over a
#     signed bus with tdm's codec (tests/integration/consumer);
#  3. the installed tdm-train trains point2d from another directory on the installed config;
#     the Python package imports from the prefix and steps a task;
#  4. cpack makes the Debian package; its contents and dependencies are checked, and where this
#     runs as root (CI) it is installed with dpkg, trains point2d from another directory, and is
#     removed again.
#   install_test.sh BUILD_DIR SOURCE_DIR
set -euo pipefail
build=$(cd "$1" && pwd) src=$(cd "$2" && pwd)
work=$(mktemp -d /tmp/tdm_install_XXXX)
trap 'rm -rf "$work"' EXIT
fail() { echo "FAIL (install): $*"; exit 1; }

prefix=$work/prefix
cmake --install "$build" --prefix "$prefix" > "$work/install.log" || fail "cmake --install failed"
for f in bin/tdm-train bin/tdm-run bin/tdm-keygen lib/libtdm_wire.a include/tdm/lcmtypes/auth_bus.h \
         include/tdm/tdm/lcmt_learner_control.hpp lib/cmake/tdm/tdmConfig.cmake share/tdm/configs/point2d.pbtxt \
         share/tdm/lcmtypes/lcmt_transition_batch.lcm share/doc/tdm/LICENSE share/doc/tdm/CITATION.cff; do
  [[ -e $prefix/$f ]] || fail "$f was not installed"
done

cmake -S "$src/tests/integration/consumer" -B "$work/consumer" -DCMAKE_PREFIX_PATH="$prefix" \
  > "$work/consumer.log" 2>&1 || { cat "$work/consumer.log"; fail "find_package(tdm) failed"; }
cmake --build "$work/consumer" > "$work/consumer_build.log" 2>&1 || { tail -n 30 "$work/consumer_build.log"; fail "the consumer did not build"; }
"$work/consumer/consumer" | grep -q "consumer ok" || fail "the consumer did not talk over the installed bus"

train_from_elsewhere() {  # BIN CONFIG: a short point2d run in a fresh directory
  local dir; dir=$(mktemp -d "$work/elsewhere_XXXX")
  (cd "$dir" && "$1" --config "$2" --set run.env_steps=600 --set eval.every_env_steps=300 > train.log 2>&1) ||
    { tail -n 20 "$dir/train.log"; fail "$1 did not train"; }
  local d; d=$(tail -n 1 "$dir/runs/point2d/progress.csv" | cut -d, -f4)
  awk -v d="$d" 'BEGIN { exit !(d >= 0 && d < 5) }' || fail "$1 ended with final distance '$d'"
  echo "$1: point2d 600 steps, final distance $d"
}
train_from_elsewhere "$prefix/bin/tdm-train" "$prefix/share/tdm/configs/point2d.pbtxt"

# the Python package, when the build has one: importable from the prefix, and it steps a task
py_check() {  # PYTHONPATH...: import tdm, step point2d, decode a message type
  PYTHONPATH="$1" /usr/bin/python3 -c '
import numpy as np, tdm
env = tdm.make_env("point2d"); env.reset(seed=0); env.step(env.action_space.sample())
obs, *_ = env.step(np.zeros(2, dtype=np.float32))
m = tdm.lcmtypes.lcmt_learner_control(); m.step_budget = 5
assert tdm.lcmtypes.lcmt_learner_control.decode(m.encode()).step_budget == 5
print("python ok", tdm.__version__)' || fail "the installed Python package does not work (PYTHONPATH=$1)"
}
if [[ -d $build/python/tdm ]]; then
  [[ -f $prefix/lib/python3/dist-packages/tdm/__init__.py ]] || fail "the Python package was not installed"
  py_check "$prefix/lib/python3/dist-packages"
  # and from the prefix's own site directory, as Debian's python3 reads /usr/local's: tdm.pth
  site=$(/usr/bin/python3 -c 'import sys; print(f"lib/python3.{sys.version_info.minor}/dist-packages")')
  [[ -f $prefix/$site/tdm.pth ]] || fail "no $site/tdm.pth under the prefix"
  /usr/bin/python3 -c "import site; site.addsitedir('$prefix/$site'); import tdm; print('pth ok', tdm.__file__)" ||
    fail "$prefix/$site/tdm.pth does not lead python3 to the package"
fi

# the Debian package
(cd "$work" && cpack -G DEB --config "$build/CPackConfig.cmake" -B "$work/pkg" > "$work/cpack.log" 2>&1) ||
  { tail -n 30 "$work/cpack.log"; fail "cpack -G DEB failed"; }
deb=$(ls "$work"/pkg/tdm_*.deb 2>/dev/null | head -1)
[[ -n $deb ]] || fail "cpack made no .deb"
depends=$(dpkg-deb -f "$deb" Depends)
for lib in libmujoco libprotobuf liblcm libsodium; do
  [[ $depends == *$lib* ]] || fail "the package does not depend on $lib (Depends: $depends)"
done
dpkg-deb -c "$deb" > "$work/contents.txt"
grep -q "\./usr/bin/tdm-train$" "$work/contents.txt" || fail "the package has no /usr/bin/tdm-train"
echo "package: $(basename "$deb"); Depends: $depends"
if [[ $(id -u) -ne 0 ]]; then
  echo "SKIP (install): dpkg -i of the package needs root; contents and dependencies checked"
  exit 0
fi
if dpkg -s tdm > /dev/null 2>&1; then
  echo "SKIP (install): a tdm package is installed on this machine already; not replacing it"
  exit 0
fi
dpkg -i "$deb" > "$work/dpkg.log" 2>&1 || { cat "$work/dpkg.log"; fail "dpkg -i failed"; }
trap 'dpkg -r tdm > /dev/null 2>&1; rm -rf "$work"' EXIT
/usr/bin/tdm-train --version > "$work/version.txt"
grep -q "$(dpkg-deb -f "$deb" Version)" "$work/version.txt" || fail "tdm-train --version does not match the package"
train_from_elsewhere /usr/bin/tdm-train /usr/share/tdm/configs/point2d.pbtxt
if [[ -d $build/python/tdm ]]; then py_check ""; fi  # Debian's python3 finds it in dist-packages
dpkg -r tdm > /dev/null || fail "dpkg -r tdm failed"
[[ ! -e /usr/bin/tdm-train ]] || fail "dpkg -r left /usr/bin/tdm-train"
echo "PASS (install)"
