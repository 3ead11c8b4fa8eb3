#!/usr/bin/env bash
# Installs what a fresh Debian 12 machine lacks, then configures and builds tdm.
#   deploy/setup.sh [extra cmake args...]
# Environment: BUILD_DIR (default build), JOBS (default: number of cores).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build_dir=${BUILD_DIR:-$root/build}
jobs=${JOBS:-$(nproc)}

packages=(
  cmake g++ make ccache pkg-config
  libeigen3-dev libspdlog-dev libfmt-dev
  libprotobuf-dev protobuf-compiler
  libmujoco-dev libqhull-dev
  liblcm-dev liblcm-bin
  libsodium-dev
  libgtest-dev libgmock-dev libbenchmark-dev clang-format
  iproute2 dpkg-dev file
  python3 gnuplot-nox
  libegl-dev libegl-mesa0 libgl1-mesa-dri ffmpeg help2man
  pybind11-dev python3-dev python3-numpy python3-pytest python3-venv python3-pip
  liblcm-java default-jdk-headless
)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "tdm setup: installing ${missing[*]}"
  sudo=""
  [[ $(id -u) -ne 0 ]] && sudo="sudo"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

mkdir -p "$build_dir"
cmake -S "$root" -B "$build_dir" -DCMAKE_BUILD_TYPE=Release "$@" > "$build_dir/cmake.log" 2>&1 ||
  { cat "$build_dir/cmake.log"; exit 1; }
cmake --build "$build_dir" -j "$jobs"
