#!/usr/bin/env bash
# Builds tdm_lcmtypes.jar (tdm's message types for lcm-spy and lcm-logplayer-gui) from
# lcmtypes/*.lcm alone: lcm-gen, javac and jar, no CMake and no C++ toolchain, so a monitoring
# laptop with the repository (or just its lcmtypes/ folder) can decode a run.
#   deploy/lcmtypes-jar.sh [OUT_JAR]        (default: tdm_lcmtypes.jar here)
# Needs Debian's liblcm-bin (lcm-gen), liblcm-java (lcm.jar) and a JDK (default-jdk-headless).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
out=${1:-$PWD/tdm_lcmtypes.jar}
lcm_jar=/usr/share/java/lcm.jar
missing=()
command -v lcm-gen > /dev/null || missing+=(liblcm-bin)
[[ -f $lcm_jar ]] || missing+=(liblcm-java)
{ command -v javac > /dev/null && command -v jar > /dev/null; } || missing+=(default-jdk-headless)
if ((${#missing[@]})); then
  echo "lcmtypes-jar.sh: missing ${missing[*]}; install with: sudo apt-get install ${missing[*]}" >&2
  exit 2
fi
work=$(mktemp -d /tmp/tdm_jar_XXXX)
trap 'rm -rf "$work"' EXIT
lcm-gen --java --jpath "$work/src" "$root"/lcmtypes/*.lcm > /dev/null
mkdir -p "$work/classes"
javac -nowarn -encoding UTF-8 -cp "$lcm_jar" -d "$work/classes" "$work"/src/tdm/*.java
jar cf "$out" -C "$work/classes" .
echo "lcmtypes-jar.sh: $out ($(ls "$work"/src/tdm/*.java | wc -l) types)"
