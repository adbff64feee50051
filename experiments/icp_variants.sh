#!/usr/bin/env bash
# Why the default ICP is the project's own (nanoflann) and PCL's are variants:
# the same fusion pipeline on one benchmark pair with the own default ICP and
# with PCL's point-to-plane and GICP in the rigid ICP stages (full clouds,
# city crop, refinement; the ground step keeps its z/tilt-only own ICP, which
# PCL cannot restrict). Accuracy = RMSE of the corrected UAV cloud against the
# truth; time = the report's fuse() seconds (median of REPEATS runs) and the
# CPU seconds of the process.
#   experiments/icp_variants.sh [BUILD_DIR] [OUT_DIR] [REPEATS]
# The pair is the Montpellier benchmark of experiments/fusion_bench.sh (six
# tiles, UAV crop 70 x 50 m; offset 5/5/1 m, yaw 3 deg, bowl 1 m); set PAIR_ARGS
# to generate another one (terraseg-bench-fusion generate options), GEN_BIN to
# generate and evaluate with another build's terraseg-bench-fusion.
set -euo pipefail
cd "$(dirname "$0")/.."
B=${1:-build}/bin
OUT=${2:-/tmp/terraseg_icp_variants}
REPEATS=${3:-3}
export OMP_WAIT_POLICY=${OMP_WAIT_POLICY:-passive} OMP_NUM_THREADS=${OMP_NUM_THREADS:-2}
M=../shared/data/real/montpellier
PAIR_ARGS=${PAIR_ARGS:-"--uav-source $M/77050_627755.las $M/77050_627760.las $M/77055_627755.las $M/77055_627760.las
  $M/77060_627755.las $M/77060_627760.las --crop-center 770575 6277550 --crop-size 70 50 --offset 5 5 1 --yaw 3
  --bowl 1.0 --uav-noise 0.02 --city-density 1 --city-noise 0.05 --seed 1"}
mkdir -p "$OUT/pair"
echo "load before: $(uptime)"
# shellcheck disable=SC2086
"${GEN_BIN:-$B}/terraseg-bench-fusion" generate $PAIR_ARGS --out "$OUT/pair" 2>&1 | tail -1
median() { sort -g | awk '{a[NR]=$1} END {print (NR % 2) ? a[(NR + 1) / 2] : (a[NR / 2] + a[NR / 2 + 1]) / 2}'; }
printf '\n| ICP in the rigid stages | RMSE (m) | fuse() s, median of %s | CPU s (user+sys), median | time / default |\n' "$REPEATS"
printf '|---|---|---|---|---|\n'
base=""
for v in default pcl_point_to_plane pcl_gicp; do
  sets=()
  [ "$v" != default ] && sets=(--set icp_full.variant=$v --set icp_crop.variant=$v --set icp_refine.variant=$v)
  : > "$OUT/$v.secs"; : > "$OUT/$v.cpu"
  for r in $(seq "$REPEATS"); do
    /usr/bin/time -f "%U %S" -o "$OUT/$v.time" "$B/terraseg-fuse" --quiet --uav "$OUT/pair/uav.las" \
      --city "$OUT/pair/city.las" --output "$OUT/$v.fused.las" --uav-out "$OUT/$v.uav.las" --report "$OUT/$v.json" \
      "${sets[@]}"
    python3 -c 'import json, sys; print(json.load(open(sys.argv[1]))["seconds"]["fuse"])' "$OUT/$v.json" >> "$OUT/$v.secs"
    awk '{print $1 + $2}' "$OUT/$v.time" >> "$OUT/$v.cpu"
  done
  rmse=$("${GEN_BIN:-$B}/terraseg-bench-fusion" evaluate --truth "$OUT/pair/truth.las" --corrected "$OUT/$v.uav.las" |
    sed -E 's/.* rmse ([0-9.]+) .*/\1/')
  s=$(median < "$OUT/$v.secs"); c=$(median < "$OUT/$v.cpu")
  [ -z "$base" ] && base=$s
  printf '| %s | %s | %.2f | %.2f | %.1fx |\n' "$v" "$rmse" "$s" "$c" "$(echo "$s / $base" | bc -l)"
done
echo
echo "points: $(python3 -c 'import json, sys; r = json.load(open(sys.argv[1])); print(r["stages"][1]["icp"]["source_points"], "UAV /", r["stages"][1]["icp"]["target_points"], "city in ICP 1")' "$OUT/default.json" 2>/dev/null || echo "see $OUT/default.json")"
echo "load after: $(uptime)"
