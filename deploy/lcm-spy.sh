#!/usr/bin/env bash
# Starts lcm-spy with tdm's message types decoded. Builds the types jar first from
# lcmtypes/*.lcm alone (deploy/lcmtypes-jar.sh: no CMake, no C++ build) and installs what
# lcm-spy needs on Debian 12. An installed tdm has the jar in /usr/share/tdm/lcmtypes.
#   deploy/lcm-spy.sh [--lcm-url URL]      (default udpm://239.255.76.67:7667?ttl=0)
# Decode a recording instead: lcm-logplayer-gui run.lcmlog with the same CLASSPATH.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${BUILD_DIR:-$root/build}
url="udpm://239.255.76.67:7667?ttl=0"
[[ ${1:-} == --lcm-url ]] && url=$2

need=()
for p in liblcm-bin liblcm-java libjchart2d-java default-jdk-headless; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || need+=("$p")
done
if ((${#need[@]})); then
  sudo=""; [[ $(id -u) -ne 0 ]] && sudo=sudo
  $sudo apt-get update -qq && DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq "${need[@]}"
fi
mkdir -p "$build/lcmtypes"
jar="$build/lcmtypes/tdm_lcmtypes.jar"
"$root/deploy/lcmtypes-jar.sh" "$jar"

# Debian's lcm-spy passes a JVM option JDK 17 rejects; jchart2d draws the plots
export JAVA_TOOL_OPTIONS="${JAVA_TOOL_OPTIONS:-} -XX:+IgnoreUnrecognizedVMOptions"
export CLASSPATH="$jar:/usr/share/java/lcm.jar:/usr/share/java/jchart2d.jar${CLASSPATH:+:$CLASSPATH}"
exec lcm-spy --lcm-url="$url"
