#!/usr/bin/env bash
# Fusion speed (issue 18, item 7), beside the PCL point-to-point ICP baseline:
#  - the Dutch pair: a 70 x 75 m crop of delft/ahn3_delft_2.las (~47k UAV points: fewer than the 66k of issue 18,
#    2 cm noise, offset 5/5/1 m, yaw 3 deg, bowl 1 m) against the whole file thinned
#    to 5.3 pts/m2 (~88k city points, 5 cm noise);
#  - 2 x 1M: the Montpellier crop of fusion_bench.sh resampled to 1M UAV + 1M city points.
# Each pair: terraseg-fuse three times (registration = the report's seconds.fuse
# minus nothing else: fuse() + corrected UAV + merge; end to end = /usr/bin/time
# wall of the process), the accuracy, then PCL's ICP alone on the same pair.
#   experiments/fusion_speed.sh [BUILD_DIR] [OUT_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
B=${1:-build}/bin
OUT=${2:-/tmp/terraseg_fusion_speed}
. experiments/fusion_common.sh
echo "== fusion speed, $OMP_NUM_THREADS threads, load average $(cut -d' ' -f1-3 /proc/loadavg), $(nproc) cores"
mkdir -p "$OUT/dutch" "$OUT/million"
"$B/terraseg-bench-fusion" generate --uav-source $R/delft/ahn3_delft_2.las --out "$OUT/dutch" \
  --crop-center 85036 447530 --crop-size 70 75 --offset 5 5 1 --yaw 3 --bowl 1.0 \
  --uav-noise 0.02 --city-density 5.3 --city-noise 0.05 --seed 1
"$B/terraseg-bench-fusion" generate --uav-source "${MTP[@]}" --out "$OUT/million" \
  --crop-center 770575 6277550 --crop-size 70 50 --offset 5 5 1 --yaw 3 --bowl 1.0 \
  --uav-noise 0.02 --city-density 0 --city-noise 0.05 --uav-points 1000000 --city-points 1000000 --seed 2
for pair in dutch million; do
  D=$OUT/$pair
  echo "== $pair: $(python3 -c 'import json,sys; d=json.load(open(sys.argv[1])); print(d["uav_points"], "UAV +", d["city_points"], "city points")' "$D/truth.json")"
  for i in 1 2 3; do
    /usr/bin/time -f "run $i: end to end wall %e s, user %U s, sys %S s, max RSS %M KB" "$B/terraseg-fuse" --quiet \
      --uav "$D/uav.las" --city "$D/city.las" --output "$D/fused.las" --uav-out "$D/uav_out.las" --report "$D/report.json"
    python3 -c 'import json, sys; r = json.load(open(sys.argv[1])); s = r["seconds"]
st = " ".join("%s %.3f" % (x["name"], x["seconds"]) for x in r["stages"] if x["seconds"] > 0)
print("   seconds:", json.dumps(s), "| stages:", st, "| verdict", r["verdict"])' "$D/report.json"
  done
  "$B/terraseg-bench-fusion" evaluate --truth "$D/truth.las" --corrected "$D/uav_out.las"
  echo "   baseline in the same run: PCL point-to-point ICP alone on the same pair"
  "$B/terraseg-bench-fusion" pcl-baseline --uav "$D/uav.las" --city "$D/city.las" --truth "$D/truth.las" 2>/dev/null
done
echo "load average at the end $(cut -d' ' -f1-3 /proc/loadavg)"
