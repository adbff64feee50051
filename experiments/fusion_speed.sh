#!/usr/bin/env bash
# Fusion speed (issue 18, item 7), beside the PCL point-to-point ICP baseline:
#  - the Dutch pair of issue 18 ("66k + 88k"): a 70 x 105 m crop of delft/ahn3_delft_2.las (67.5k UAV points,
#    2 cm noise, offset 5/5/1 m, yaw 3 deg, bowl 1 m) against the whole file thinned
#    to 5.3 pts/m2 (~88k city points, 5 cm noise);
#  - 2 x 1M: the Montpellier crop of fusion_bench.sh resampled to 1M UAV + 1M city points.
# Each pair: terraseg-fuse three times (registration = the report's seconds.fuse
# minus nothing else: fuse() + corrected UAV + merge; end to end = /usr/bin/time
# wall of the process), the accuracy, then PCL's ICP alone on the same pair.
#   [BASE_BUILD=OTHER_BUILD_DIR] experiments/fusion_speed.sh [BUILD_DIR] [OUT_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
B=${1:-build}/bin
OUT=${2:-/tmp/terraseg_fusion_speed}
. experiments/fusion_common.sh
echo "== fusion speed, $OMP_NUM_THREADS threads, load average $(cut -d' ' -f1-3 /proc/loadavg), $(nproc) cores"
mkdir -p "$OUT/dutch" "$OUT/million"
"$B/terraseg-bench-fusion" generate --uav-source $R/delft/ahn3_delft_2.las --out "$OUT/dutch" \
  --crop-center 85036 447530 --crop-size 70 105 --offset 5 5 1 --yaw 3 --bowl 1.0 \
  --uav-noise 0.02 --city-density 5.3 --city-noise 0.05 --seed 1
"$B/terraseg-bench-fusion" generate --uav-source "${MTP[@]}" --out "$OUT/million" \
  --crop-center 770575 6277550 --crop-size 70 50 --offset 5 5 1 --yaw 3 --bowl 1.0 \
  --uav-noise 0.02 --city-density 0 --city-noise 0.05 --uav-points 1000000 --city-points 1000000 --seed 2
# One timed terraseg-fuse run: BIN TAG RUN PAIR_DIR (the wall time goes to $D/wall_TAG.txt too).
fuse_once() {
  local bin=$1 tag=$2 i=$3 D=$4
  /usr/bin/time -o "$D/time.txt" -f "%e %U %S %M" "$bin/terraseg-fuse" --quiet \
    --uav "$D/uav.las" --city "$D/city.las" --output "$D/fused_$tag.las" --uav-out "$D/uav_out_$tag.las" --report "$D/report_$tag.json"
  read -r wall user sys rss < "$D/time.txt"
  echo "$wall" >> "$D/wall_$tag.txt"
  python3 -c 'import json, sys; r = json.load(open(sys.argv[1])); s = r["seconds"]
print("%s run %s: end to end wall %s s, user %s s, sys %s s, max RSS %s KB" % tuple(sys.argv[2:8]))
st = " ".join("%s %.3f" % (x["name"], x["seconds"]) for x in r["stages"] if x["seconds"] > 0)
print("   seconds:", json.dumps({k: round(v, 3) for k, v in s.items()}), "| stages:", st, "| verdict", r["verdict"])' \
    "$D/report_$tag.json" "$tag" "$i" "$wall" "$user" "$sys" "$rss"
}
median() { sort -g "$1" | awk '{a[NR] = $1} END {print (NR % 2) ? a[(NR + 1) / 2] : (a[NR / 2] + a[NR / 2 + 1]) / 2}'; }
# BASE_BUILD=DIR: the terraseg-fuse of another build (say, the previous revision) timed in turn with this one.
for pair in dutch million; do
  D=$OUT/$pair
  rm -f "$D"/wall_*.txt
  echo "== $pair: $(python3 -c 'import json,sys; d=json.load(open(sys.argv[1])); print(d["uav_points"], "UAV +", d["city_points"], "city points")' "$D/truth.json")"
  for i in 1 2 3; do
    fuse_once "$B" this "$i" "$D"
    [[ -n "${BASE_BUILD:-}" ]] && fuse_once "$BASE_BUILD/bin" base "$i" "$D"
  done
  echo "   median end-to-end wall: this build $(median "$D/wall_this.txt") s"
  if [[ -n "${BASE_BUILD:-}" ]]; then
    echo "   median end-to-end wall: $BASE_BUILD $(median "$D/wall_base.txt") s; ratio this / base" \
      "$(python3 -c 'import sys; print("%.2f" % (float(sys.argv[1]) / float(sys.argv[2])))' "$(median "$D/wall_this.txt")" "$(median "$D/wall_base.txt")")"
  fi
  "$B/terraseg-bench-fusion" evaluate --truth "$D/truth.las" --corrected "$D/uav_out_this.las"
  echo "   baseline in the same run: PCL point-to-point ICP alone on the same pair"
  "$B/terraseg-bench-fusion" pcl-baseline --uav "$D/uav.las" --city "$D/city.las" --truth "$D/truth.las" 2>/dev/null
done
echo "load average at the end $(cut -d' ' -f1-3 /proc/loadavg)"
