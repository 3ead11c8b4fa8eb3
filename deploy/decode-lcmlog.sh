#!/usr/bin/env bash
# Decodes a recorded lcm-logger log with the tdm types jar, as lcm-spy would, and prints
# the events per channel and type (exit 1 if any event does not decode).
#   deploy/decode-lcmlog.sh runs/launch-*/run.lcmlog
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${BUILD_DIR:-$root/build}
jar=$build/lcmtypes/tdm_lcmtypes.jar
[[ -f $jar ]] || { echo "decode-lcmlog.sh: $jar missing (install liblcm-java and a JDK, rebuild)" >&2; exit 1; }
out=$build/deploy-tools
mkdir -p "$out"
cp=$jar:/usr/share/java/lcm.jar
javac -d "$out" -cp "$cp" "$root/deploy/tools/DecodeLog.java"
exec java -Dtdm.jar="$jar" -cp "$cp:$out" DecodeLog "$1"
