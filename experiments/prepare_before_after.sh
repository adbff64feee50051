#!/usr/bin/env bash
# terraseg-prepare before/after the one-pass band buckets: the stores of a
# default run (in memory) and of a streamed run (max_points_in_memory forces
# row bands) must have identical tile tables and voxel arrays (h5dump -d of
# every dataset), and the streamed run's input passes no longer grow with
# rotations x bands. OLD_BIN: a build of the previous revision.
# Usage: OLD_BIN=/path/to/old/bin experiments/prepare_before_after.sh [OUT]
#        (log: experiments/logs/prepare_before_after.txt)
set -euo pipefail
BIN=${BIN:-build/bin}
OLD_BIN=${OLD_BIN:?set OLD_BIN to the bin folder of the previous revision}
REAL=${REAL:-../shared/data/real}
OUT=${1:-experiments/out/prepare_before_after}
LOG=${LOG:-experiments/logs/prepare_before_after.txt}
mkdir -p "$OUT" "$(dirname "$LOG")"
: > "$LOG"
say() { echo "$@" | tee -a "$LOG"; }
say "# prepare_before_after.sh $(date -u +%FT%TZ) new $(git rev-parse --short HEAD 2>/dev/null || echo unknown), $(nproc) cores"
IN=("$REAL/montpellier/77050_627755.las" "$REAL/montpellier/77055_627755.las")
datasets() { h5dump -H "$1" | awk '/DATASET "/ {gsub(/"/,"",$2); print $2}'; }
run() {  # label bin store options...
  local label=$1 bin=$2 store=$3; shift 3
  local t0 t1
  t0=$(date +%s.%N)
  nice -n 10 "$bin/terraseg-prepare" --quiet "$@" --output "$store" "${IN[@]}" > "$store.txt"
  t1=$(date +%s.%N)
  say "$label: $(grep -E '^(tiles|passes)' "$store.txt" | tr '\n' ' ')seconds $(echo "$t1 - $t0" | bc)"
}
compare() {  # a.h5 b.h5
  local diffs=0 n=0
  for d in /feature_names /tiles/tile_ix /tiles/tile_iy /tiles/rotation /tiles/rotation_deg /tiles/scene_centre \
           /tiles/origin /tiles/voxel_offset /tiles/column_anchor /voxels/coords /voxels/features /voxels/labels \
           /voxels/point_count; do
    n=$((n + 1))
    cmp -s <(h5dump -d "$d" "$1" | tail -n +3) <(h5dump -d "$d" "$2" | tail -n +3) || { diffs=$((diffs + 1)); say "  differs: $d"; }
  done
  say "  $n datasets compared with h5dump, $diffs differ"
}
run "old default (6 rotations, in memory)" "$OLD_BIN" "$OUT/old_default.h5"
run "new default (6 rotations, in memory)" "$BIN" "$OUT/new_default.h5"
compare "$OUT/old_default.h5" "$OUT/new_default.h5"
S=(--set max_points_in_memory=60000 --set chunk_points=50000)
run "old streamed (6 rotations, bands of <= 60000 points)" "$OLD_BIN" "$OUT/old_streamed.h5" "${S[@]}"
run "new streamed (6 rotations, bands of <= 60000 points)" "$BIN" "$OUT/new_streamed.h5" "${S[@]}"
compare "$OUT/old_streamed.h5" "$OUT/new_streamed.h5"
compare "$OUT/new_default.h5" "$OUT/new_streamed.h5"
