#!/usr/bin/env bash
# Cold build CPU time of a source tree: configure + build every target
# (libraries, binaries, tests), or only the TARGETs given (with what they
# need), in a fresh build folder with no ccache reads (CCACHE_RECACHE: every file compiled, results stored).
# Usage: experiments/cold_build_time.sh SOURCE_DIR BUILD_DIR [JOBS [TARGET...]]
# Prints "cold_build SOURCE rev targets user_s sys_s cpu_s wall_s". CPU time
# (user+sys) is the figure to compare on a shared machine; wall time is noisy there.
set -euo pipefail
SRC="$(cd "$1" && pwd)"
BUILD="$2"
JOBS="${3:-2}"
shift $(( $# < 3 ? $# : 3 ))
TARGETS=("$@")
TARGET_ARGS=""
[ ${#TARGETS[@]} -gt 0 ] && TARGET_ARGS="--target ${TARGETS[*]}"
rm -rf "$BUILD"
mkdir -p "$BUILD"
export CCACHE_RECACHE=1  # compile every file (no cache reads), store the results
T="$BUILD/time.txt"
/usr/bin/time -f "%U %S %e" -o "$T" bash -c \
  "cmake -S '$SRC' -B '$BUILD' -DCMAKE_BUILD_TYPE=Release >/dev/null && nice -n 15 cmake --build '$BUILD' -j$JOBS $TARGET_ARGS >'$BUILD/build.log' 2>&1"
read -r U S E < "$T"
echo "cold_build $SRC rev=$(git -C "$SRC" rev-parse --short HEAD) targets=${TARGETS[*]:-all} user_s=$U sys_s=$S cpu_s=$(echo "$U + $S" | bc) wall_s=$E"
