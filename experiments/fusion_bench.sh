#!/usr/bin/env bash
# Fusion benchmark (issue 7): Montpellier (exact truth), Toronto (two real
# epochs) and the 2 x 1M-point speed run. Prints every table RESULTS.md quotes.
#   experiments/fusion_bench.sh [BUILD_DIR] [OUT_DIR]
# OMP_WAIT_POLICY=passive: on a shared, oversubscribed machine libgomp's
# spinning threads otherwise cost more than they gain.
set -euo pipefail
cd "$(dirname "$0")/.."
B=${1:-build}/bin
OUT=${2:-/tmp/terraseg_fusion_bench}
. experiments/fusion_common.sh
mkdir -p "$OUT/montpellier" "$OUT/toronto" "$OUT/speed"

echo "== Montpellier: 6 tiles merged; UAV crop 70 x 50 m, 2 cm noise; city thinned to 1 pt/m2, 5 cm noise;"
echo "   offset 5/5/1 m, yaw 3 deg, bowl 1.0 m"
"$B/terraseg-bench-fusion" run --uav-source "${MTP[@]}" --out "$OUT/montpellier" \
  --crop-center 770575 6277550 --crop-size 70 50 --offset 5 5 1 --yaw 3 --bowl 1.0 \
  --uav-noise 0.02 --city-density 1 --city-noise 0.05 --seed 1 2>/dev/null

echo "== Toronto: UAV = 250 x 250 m crop of ttp_2023 (2 cm noise), city = ttp_2015 as captured;"
echo "   offset 5/5/1 m, yaw 3 deg, bowl 1.5 m"
"$B/terraseg-bench-fusion" run --uav-source $R/toronto/ttp_2023.las --city-source $R/toronto/ttp_2015.las \
  --out "$OUT/toronto" --crop-center 634250 4831665 --crop-size 250 250 --offset 5 5 1 --yaw 3 --bowl 1.5 \
  --uav-noise 0.02 --city-density 0 --city-noise 0 --seed 1 2>/dev/null
echo "== Toronto control: the undistorted 2023 crop (truth.las) registered to 2015 (what the epochs disagree by)"
"$B/terraseg-fuse" --quiet --uav "$OUT/toronto/truth.las" --city "$OUT/toronto/city.las" \
  --output "$OUT/toronto/fused_truth.las" --uav-out "$OUT/toronto/uav_truth_reg.las" --report "$OUT/toronto/report_truth.json"
"$B/terraseg-bench-fusion" evaluate --truth "$OUT/toronto/truth.las" --corrected "$OUT/toronto/uav_truth_reg.las"

echo "== Speed: 1M UAV points (Montpellier crop resampled) + 1M city points, $OMP_NUM_THREADS threads"
"$B/terraseg-bench-fusion" generate --uav-source "${MTP[@]}" --out "$OUT/speed" \
  --crop-center 770575 6277550 --crop-size 70 50 --offset 5 5 1 --yaw 3 --bowl 1.0 \
  --uav-noise 0.02 --city-density 0 --city-noise 0.05 --uav-points 1000000 --city-points 1000000 --seed 2 2>/dev/null
for i in 1 2 3; do
  /usr/bin/time -f "run $i: wall %e s, user %U s, max RSS %M KB" "$B/terraseg-fuse" --quiet --uav "$OUT/speed/uav.las" \
    --city "$OUT/speed/city.las" --output "$OUT/speed/fused.las" --uav-out "$OUT/speed/uav_out.las" --report "$OUT/speed/report.json"
  python3 -c 'import json, sys; print("\"seconds\":", json.dumps(json.load(open(sys.argv[1]))["seconds"]))' "$OUT/speed/report.json"
done
"$B/terraseg-bench-fusion" evaluate --truth "$OUT/speed/truth.las" --corrected "$OUT/speed/uav_out.las"
echo "   baseline in the same run: PCL point-to-point ICP alone on the same 2 x 1M pair"
"$B/terraseg-bench-fusion" pcl-baseline --uav "$OUT/speed/uav.las" --city "$OUT/speed/city.las" --truth "$OUT/speed/truth.las" 2>/dev/null
