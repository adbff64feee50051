#!/usr/bin/env bash
# Scale-out figures of catalog inference (RESULTS.md, "Scale-out"), with the
# shipped default model, on this machine:
#   1. border exactness: a real file cut into 4 quarters (off the tile grid)
#      labelled as a catalog, against the whole file (catalog_compare.py),
#      with and without the neighbours' context;
#   2. wall time of the 6-tile montpellier catalog as a Slurm job array of 1
#      and of 2 shards on a single-node cluster (local_cluster.sh; needs root),
#      the 2-shard outputs compared byte for byte with the 1-shard ones;
#   3. the same catalog with --no-context (one process): the cost of the
#      halo context reads;
#   4. the per-file figures (points, seconds from the manifests) and the
#      estimate for 1,000 km2 at 10 pts/m2 they give.
# Log: experiments/logs/scaleout_infer.log. Run after building terraseg-infer,
# terraseg-crop and terraseg-manifest (build/bin).
set -euo pipefail
cd "$(dirname "$0")/.."
REPO=$(pwd)
BIN=$REPO/build/bin
REAL=$REPO/../shared/data/real
CKPT=$REPO/models/default
LOG=$REPO/experiments/logs/scaleout_infer.log
W=$(mktemp -d "${TMPDIR:-/tmp}/terraseg-scaleout-XXXXXX")
trap 'rm -rf "$W"' EXIT
mkdir -p "$(dirname "$LOG")"
exec > >(tee "$LOG") 2>&1
echo "# scaleout_infer.sh, $(date -u +%Y-%m-%dT%H:%M:%SZ), $(nproc) cores, git $(git rev-parse --short HEAD)"

echo "## 1. border exactness (4 quarters of one file vs the whole file)"
quarters() {  # FILE XSPLIT YSPLIT DIR
  mkdir -p "$4"
  "$BIN/terraseg-crop" --input "$1" --output "$W/w.las" --half west --split-at "$2" --quiet
  "$BIN/terraseg-crop" --input "$1" --output "$W/e.las" --half east --split-at "$2" --quiet
  for h in w e; do
    "$BIN/terraseg-crop" --input "$W/$h.las" --output "$4/${h}s.las" --half south --split-at "$3" --quiet
    "$BIN/terraseg-crop" --input "$W/$h.las" --output "$4/${h}n.las" --half north --split-at "$3" --quiet
  done
}
for spec in "montpellier_dense/mnx_bat.las 931147 6449672" "montpellier/77050_627755.las 770521.3 6277523.7"; do
  set -- $spec
  name=$(basename "$1" .las)
  quarters "$REAL/$1" "$2" "$3" "$W/q_$name"
  "$BIN/terraseg-infer" --input "$REAL/$1" --output "$W/whole_$name.las" --checkpoint "$CKPT" --quiet
  "$BIN/terraseg-infer" --input "$W/q_$name" --output-dir "$W/qo_$name" --checkpoint "$CKPT" --quiet
  "$BIN/terraseg-infer" --input "$W/q_$name" --output-dir "$W/qn_$name" --checkpoint "$CKPT" --quiet --no-context
  echo "$name, catalog of 4 with context:"
  python3 experiments/catalog_compare.py "$W/whole_$name.las" "$W/qo_$name"/*.las
  echo "$name, catalog of 4 without context (--no-context):"
  python3 experiments/catalog_compare.py "$W/whole_$name.las" "$W/qn_$name"/*.las
done

CAT=$REAL/montpellier
echo "## 2. Slurm job array over the montpellier catalog ($(ls "$CAT"/*.las | wc -l) files)"
cat >"$W/arrays.sh" <<ARR
set -e
for n in 1 2; do
  t0=\$(date +%s.%N)
  sbatch --wait --array=0-\$((n - 1)) --cpus-per-task=\$(( $(nproc) / n )) --output="$W/task-\$n-%a.out" \
    "$REPO/experiments/slurm/infer_array.sh" "$CAT" "$W/shards\$n" --checkpoint "$CKPT" >/dev/null
  t1=\$(date +%s.%N)
  echo "shards \$n: job wall \$(echo "\$t1 - \$t0" | bc) s"
done
ARR
TERRASEG_BIN=$BIN experiments/slurm/local_cluster.sh "$W/cluster" bash "$W/arrays.sh"
same=0
for f in "$W"/shards1/*.las; do cmp -s "$f" "$W/shards2/$(basename "$f")" && same=$((same + 1)); done
echo "2 shards vs 1 shard: $same of $(ls "$W"/shards1/*.las | wc -l) outputs byte-identical"
"$BIN/terraseg-manifest" --output-dir "$W/shards2" --verify

echo "## 3. one process, with and without the halo context"
for mode in context no-context; do
  extra=()
  [ $mode = no-context ] && extra=(--no-context)
  t0=$(date +%s.%N)
  "$BIN/terraseg-infer" --input "$CAT" --output-dir "$W/one_$mode" --checkpoint "$CKPT" --quiet --summary "${extra[@]}" \
    | sed "s/^/$mode: /"
  t1=$(date +%s.%N)
  echo "$mode: wall $(echo "$t1 - $t0" | bc) s"
done

echo "## 4. per-file figures and the 1,000 km2 estimate"
python3 - "$W/one_context" "$W/one_no-context" <<'PY'
import json, glob, os, sys, statistics
def files(d):
    m = json.load(open(glob.glob(d + "/manifest-*.json")[0]))
    return {e["name"]: e for e in m["files"]}
ctx, no = files(sys.argv[1]), files(sys.argv[2])
print("file points seconds(context) seconds(no-context) pts/s(context)")
for n in sorted(ctx):
    print(n, ctx[n]["points"], round(ctx[n]["seconds"], 2), round(no[n]["seconds"], 2),
          round(ctx[n]["points"] / ctx[n]["seconds"]))
pts = sum(e["points"] for e in ctx.values())
s_ctx = sum(e["seconds"] for e in ctx.values()); s_no = sum(e["seconds"] for e in no.values())
rate = statistics.median(e["points"] / e["seconds"] for e in ctx.values())
cores = os.cpu_count()
print(f"median throughput of one process on {cores} cores: {rate:.0f} pts/s = {rate / cores:.0f} pts/s per core")
total = 1000e6 * 10  # 1,000 km2 at 10 pts/m2
core_hours = total / (rate / cores) / 3600
print(f"1,000 km2 at 10 pts/m2 = {total:.0e} points: {core_hours:.0f} core-hours at that rate "
      f"(context reads included, as measured here)")
for nodes in (1, 10, 50, 100):
    print(f"  {nodes} nodes x 32 cores (one 2-core shard per 2 cores, throughput per core as here): "
          f"{core_hours / (nodes * 32):.1f} h wall")
PY
