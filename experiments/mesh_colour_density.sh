#!/usr/bin/env bash
# The colour-aware path on dense synthetic photogrammetric meshes of fresh seeds (issue 17 acceptance:
# weighted F1 >= 0.90 on dense aircraft- and UAV-style scenes no training saw), across the sampling
# densities a user may pick: for each style, seed of TEST_SEEDS (not in experiments/mesh_colour.sh's
# training 101-104, 106-141, 144-173 or validation 105, 142, 143, nor mesh_tables.sh's 31-35) and
# scene size of SIZES, terraseg-synth --mesh (labelled PLY, SUM codes, face and vertex colours) ->
# terraseg-mesh-sample at each of DENSITIES pts/m2 and at configs/mesh-sum.yaml's own density
# ("default", no --density) -> terraseg-infer with its own checkpoint choice (model.colour: auto) ->
# terraseg-eval by point and, with --mesh, by face area (weighted F1 over ground / building / tree).
# Prints one markdown table and the median / min per style.
# Usage: experiments/mesh_colour_density.sh [BUILD_DIR] [OUT_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${1:-build}
OUT=${2:-experiments/out/mesh_colour_density}
CFG=configs/mesh-sum.yaml BIN="$BUILD/bin"
TEST_SEEDS=${TEST_SEEDS:-"24 25"}
SIZES=${SIZES:-"100 150"}
DENSITIES=${DENSITIES:-"10 20 40"}
mkdir -p "$OUT"
echo "machine: $(uptime)"
wf1() { grep -E '^\| weighted avg' "$1" | sed -n "${2}p" | cut -d'|' -f5 | tr -d ' '; }
rows="$OUT/rows.tsv"
: > "$rows"
t0=$(date +%s)
for st in aircraft uav; do
  for s in $TEST_SEEDS; do
    for w in $SIZES; do
      d="$OUT/${st}_${s}_$w"
      mkdir -p "$d"
      [[ -s "$d/scene.ply" ]] || "$BIN/terraseg-synth" -q --style "$st" --seed "$s" --size-m "$w" \
        --set mesh_labels=sum --output "$d/scene.las" --mesh "$d/scene.ply" > /dev/null
      for dens in $DENSITIES default; do
        dn=()
        [[ $dens != default ]] && dn=(--density "$dens")
        in="$d/sample_$dens.las" pred="$d/pred_$dens.las" ev="$d/eval_$dens.txt" log="$d/infer_$dens.txt"
        "$BIN/terraseg-mesh-sample" -q --mesh-config "$CFG" "$d/scene.ply" "$in" "${dn[@]}" > /dev/null
        nice -n 10 "$BIN/terraseg-infer" --input "$in" --output "$pred" --set threads=1 > "$log" 2>&1
        "$BIN/terraseg-eval" --truth "$in" --pred "$pred" --mesh-config "$CFG" --mesh "$d/scene.ply" -q > "$ev"
        used=$(basename "$(grep -m1 '^terraseg: checkpoint ' "$log" | cut -d' ' -f3)")
        n=$(grep -m1 -oE 'points [0-9]+' "$log" | cut -d' ' -f2)
        [[ $dens == default ]] && dens="default ($(awk '/^density:/ {print $2}' "$CFG"))"
        printf '%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\n' "$st" "$s" "$w" "$dens" "$n" "$used" "$(wf1 "$ev" 1)" "$(wf1 "$ev" 2)" >> "$rows"
        rm -f "$pred" "$in"
      done
    done
  done
done
echo
echo "| style | seed | size m | pts/m2 | points | checkpoint | point weighted F1 | face-area weighted F1 |"
echo "|---|---|---|---|---|---|---|---|"
awk -F'\t' '{printf "| %s | %s | %s | %s | %s | %s | %s | %s |\n", $1, $2, $3, $4, $5, $6, $7, $8}' "$rows"
echo
python3 - "$rows" <<'PY'
import statistics, sys
rows = [l.rstrip("\n").split("\t") for l in open(sys.argv[1]) if l.strip()]
for st in sorted({r[0] for r in rows}):
    p = [float(r[6]) for r in rows if r[0] == st]
    f = [float(r[7]) for r in rows if r[0] == st]
    print(f"  {st:9s} n={len(p)} point median {statistics.median(p):.3f} min {min(p):.3f};"
          f" face-area median {statistics.median(f):.3f} min {min(f):.3f}")
PY
echo "total: $(( $(date +%s) - t0 )) s"
