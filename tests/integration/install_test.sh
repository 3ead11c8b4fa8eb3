#!/usr/bin/env bash
# The installed tdm, used as a user would from outside the source tree:
#  1. cmake --install into a fresh prefix;
#  2. another CMake project finds it (find_package(tdm)), links tdm::tdm_wire and talks over a
#     signed bus with tdm's codec (tests/integration/consumer);
#  3. the installed tdm-train trains point2d from another directory on the installed config;
#     the Python package imports from the prefix and steps a task;
#  4. a C++ program outside the tree (examples/cpp) loads a trained run through tdm::tdm_run
#     and acts;
#  5. cpack makes the two Debian packages, tdm (runtime) and tdm-dev; their contents and
#     dependencies are checked: tdm depends on no -dev package, and every library its binaries
#     load belongs to a runtime package, so it runs where no -dev package is. Where this runs as
#     root (CI), tdm alone is installed with dpkg and trains point2d from another directory,
#     then tdm-dev, which builds the example against /usr; both are removed again.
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
         share/tdm/lcmtypes/lcmt_transition_batch.lcm share/doc/tdm/LICENSE share/doc/tdm/CITATION.cff \
         lib/libtdm_run.so.0 lib/libtdm_run.so include/tdm/run_reader.h share/doc/tdm/examples/cpp/act.cc \
         share/tdm/models/point2d.xml share/tdm/deploy/launch.sh share/tdm/deploy/plot.py \
         share/tdm/deploy/experiment.py share/tdm/docs/paper_curves.json; do
  [[ -e $prefix/$f ]] || fail "$f was not installed"
done

cmake -S "$src/tests/integration/consumer" -B "$work/consumer" -DCMAKE_PREFIX_PATH="$prefix" \
  > "$work/consumer.log" 2>&1 || { cat "$work/consumer.log"; fail "find_package(tdm) failed"; }
cmake --build "$work/consumer" > "$work/consumer_build.log" 2>&1 || { tail -n 30 "$work/consumer_build.log"; fail "the consumer did not build"; }
"$work/consumer/consumer" | grep -q "consumer ok" || fail "the consumer did not talk over the installed bus"

if command -v help2man > /dev/null; then
  [[ -s $prefix/share/man/man1/tdm-train.1 ]] || fail "no man page share/man/man1/tdm-train.1"
  grep -q "experiment config, protobuf text format" "$prefix/share/man/man1/tdm-train.1" ||
    fail "tdm-train.1 does not hold its --help"
fi

trained=""  # the last run folder train_from_elsewhere made
train_from_elsewhere() {  # BIN CONFIG: a short point2d run in a fresh directory
  local dir; dir=$(mktemp -d "$work/elsewhere_XXXX")
  trained=$dir/runs/point2d
  (cd "$dir" && "$1" --config "$2" --set run.env_steps=600 --set eval.every_env_steps=300 > train.log 2>&1) ||
    { tail -n 20 "$dir/train.log"; fail "$1 did not train"; }
  local d; d=$(tail -n 1 "$dir/runs/point2d/progress.csv" | cut -d, -f4)
  awk -v d="$d" 'BEGIN { exit !(d >= 0 && d < 5) }' || fail "$1 ended with final distance '$d'"
  echo "$1: point2d 600 steps, final distance $d"
}
train_from_elsewhere "$prefix/bin/tdm-train" "$prefix/share/tdm/configs/point2d.pbtxt"

act_example() {  # PREFIX: builds examples/cpp against the tdm installed there and acts on $trained
  local b; b=$(mktemp -d "$work/example_XXXX")
  cmake -S "$src/examples/cpp" -B "$b" -DCMAKE_PREFIX_PATH="$1" > "$b/cmake.log" 2>&1 ||
    { cat "$b/cmake.log"; fail "examples/cpp: find_package(tdm) in $1 failed"; }
  cmake --build "$b" > "$b/build.log" 2>&1 || { tail -n 30 "$b/build.log"; fail "examples/cpp did not build against $1"; }
  local got; got=$(LD_LIBRARY_PATH="$1/lib" "$b/act" "$trained" 2 2>&1) || fail "act failed: $got"
  [[ $got == *"TDM run of point2d"*"mean final distance"* ]] || fail "act printed: $got"
  echo "examples/cpp against $1: $(echo "$got" | tail -n 1)"
}
act_example "$prefix"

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

# the Debian packages
(cd "$work" && cpack -G DEB --config "$build/CPackConfig.cmake" -B "$work/pkg" > "$work/cpack.log" 2>&1) ||
  { tail -n 30 "$work/cpack.log"; fail "cpack -G DEB failed"; }
deb=$(ls "$work"/pkg/tdm_*.deb 2>/dev/null | head -1 || true)
dev_deb=$(ls "$work"/pkg/tdm-dev_*.deb 2>/dev/null | head -1 || true)
[[ -n $deb && -n $dev_deb ]] || fail "cpack made $(ls "$work/pkg"), expected tdm_*.deb and tdm-dev_*.deb"
depends=$(dpkg-deb -f "$deb" Depends)
for lib in libmujoco libprotobuf liblcm libsodium; do
  [[ $depends == *$lib* ]] || fail "tdm does not depend on $lib (Depends: $depends)"
done
[[ ! $depends =~ -dev ]] || fail "the runtime package depends on a -dev package: $depends"
dev_depends=$(dpkg-deb -f "$dev_deb" Depends)
[[ $dev_depends == *"tdm (= "* && $dev_depends == *libeigen3-dev* ]] || fail "tdm-dev Depends: $dev_depends"
dpkg-deb -c "$deb" > "$work/contents.txt"
dpkg-deb -c "$dev_deb" > "$work/dev_contents.txt"
for f in usr/bin/tdm-train usr/lib/libtdm_run.so.0 usr/share/tdm/configs/point2d.pbtxt usr/share/tdm/models/point2d.xml \
         usr/share/tdm/deploy/launch.sh; do
  grep -q "\./$f\( \|$\)" "$work/contents.txt" || fail "tdm has no /$f"
done
for f in usr/include/tdm/run_reader.h usr/lib/libtdm_wire.a usr/lib/cmake/tdm/tdmConfig.cmake; do
  grep -q "\./$f$" "$work/dev_contents.txt" || fail "tdm-dev has no /$f"
  ! grep -q "\./$f$" "$work/contents.txt" || fail "the runtime package holds /$f"
done
# what the binaries load comes from runtime packages only: removing every -dev package leaves them whole
for b in "$prefix"/bin/tdm-* "$prefix/lib/libtdm_run.so.0"; do
  for so in $(ldd "$b" | awk '/=> \// {print $3}'); do
    # (with Debian's merged /usr a library is known to dpkg under one of its two paths)
    owner=$({ dpkg -S "$so" 2>/dev/null || dpkg -S "$(readlink -f "$so")" 2>/dev/null || true; } | head -1 | cut -d: -f1)
    [[ -z $owner || ! $owner =~ -dev$ ]] || fail "$(basename "$b") loads $so from $owner, a -dev package"
  done
done
echo "packages: $(basename "$deb") (Depends: $depends); $(basename "$dev_deb")"
if [[ $(id -u) -ne 0 ]]; then
  echo "SKIP (install): dpkg -i of the packages needs root; contents and dependencies checked"
  exit 0
fi
installed() { dpkg-query -W -f='${Status}' "$1" 2>/dev/null | grep -q "install ok installed"; }
if installed tdm || installed tdm-dev; then
  echo "SKIP (install): a tdm package is installed on this machine already; not replacing it"
  exit 0
fi
trap 'dpkg --purge tdm-dev tdm > /dev/null 2>&1; rm -rf "$work"' EXIT
dpkg -i "$deb" > "$work/dpkg.log" 2>&1 || { cat "$work/dpkg.log"; fail "dpkg -i tdm failed"; }
/usr/bin/tdm-train --version > "$work/version.txt"
grep -q "$(dpkg-deb -f "$deb" Version)" "$work/version.txt" || fail "tdm-train --version does not match the package"
train_from_elsewhere /usr/bin/tdm-train /usr/share/tdm/configs/point2d.pbtxt
if [[ -d $build/python/tdm ]]; then py_check ""; fi  # Debian's python3 finds it in dist-packages
dpkg -i "$dev_deb" > "$work/dpkg_dev.log" 2>&1 || { cat "$work/dpkg_dev.log"; fail "dpkg -i tdm-dev failed"; }
act_example /usr
dpkg --purge tdm-dev tdm > /dev/null || fail "dpkg --purge tdm-dev tdm failed"
[[ ! -e /usr/bin/tdm-train && ! -e /usr/include/tdm/run_reader.h ]] || fail "dpkg --purge left files behind"
! installed tdm || fail "tdm still installed after dpkg --purge"
echo "PASS (install)"
