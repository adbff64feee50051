#!/bin/sh
# Builds the libFuzzer targets with clang (ASan + UBSan) and, with "run",
# fuzzes each for FUZZ_SECONDS (default 120) from a generated seed corpus.
#   tests/fuzz/build.sh [run]        (from the repository root)
# Outputs in build-fuzz/: fuzz_las, fuzz_ply, fuzz_laz, make_seeds, corpus/{las,ply,laz},
# crash-* files if a target fails.
set -eu
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
OUT="$ROOT/build-fuzz"
CXX=${CXX_FUZZ:-clang++-14}
FLAGS="-std=c++17 -g -O1 -fno-omit-frame-pointer -fsanitize=address,undefined -fno-sanitize-recover=undefined"
INC="-I$ROOT -I/usr/include/eigen3"
SRC="$(ls "$ROOT"/data/io/las_*.cpp "$ROOT"/data/io/laz_*.cpp) $ROOT/data/io/ply_io.cpp $ROOT/data/core/point_cloud.cpp $ROOT/data/core/atomic_file.cpp $ROOT/data/core/log.cpp"
mkdir -p "$OUT"
$CXX $FLAGS -fsanitize=fuzzer $INC -I"$ROOT/tests/fuzz" "$ROOT/tests/fuzz/fuzz_las.cpp" $SRC -o "$OUT/fuzz_las"
$CXX $FLAGS -fsanitize=fuzzer $INC -I"$ROOT/tests/fuzz" "$ROOT/tests/fuzz/fuzz_ply.cpp" $SRC -o "$OUT/fuzz_ply"
$CXX $FLAGS -fsanitize=fuzzer $INC -I"$ROOT/tests/fuzz" "$ROOT/tests/fuzz/fuzz_laz.cpp" $SRC -o "$OUT/fuzz_laz"
$CXX $FLAGS $INC "$ROOT/tests/fuzz/make_seeds.cpp" $SRC -o "$OUT/make_seeds"
echo "built $OUT/fuzz_las $OUT/fuzz_ply $OUT/fuzz_laz"
if [ "${1:-}" = "run" ]; then
  SECS=${FUZZ_SECONDS:-120}
  REAL="$ROOT/../shared/data/real"
  [ -d "$REAL" ] || REAL=""
  "$OUT/make_seeds" "$OUT/corpus/las" "$OUT/corpus/ply" "$OUT/corpus/laz" $REAL
  cd "$OUT"
  for t in las ply laz; do
    echo "fuzzing $t for ${SECS}s"
    ASAN_OPTIONS=detect_leaks=1 ./fuzz_$t -max_total_time="$SECS" -max_len=65536 -rss_limit_mb=2048 \
      -timeout=10 -print_final_stats=1 "corpus/$t"
  done
fi
