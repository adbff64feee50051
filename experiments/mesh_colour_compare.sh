#!/usr/bin/env bash
# Colour-aware (models/colour) vs colour-blind (models/default) checkpoint, and what
# terraseg-infer picks by itself (model.colour: auto), on coloured and uncoloured data (issue 17):
#   synthetic: aircraft- and UAV-style labelled PLY meshes of TEST_SEEDS (no training saw them:
#     experiments/pretrain.sh used 101-102, experiments/mesh_colour.sh 101-104, 106-141 and 144-173,
#     its validation 105, 142, 143), through the mesh path: terraseg-mesh-sample at DENSITY pts/m2 ->
#     terraseg-infer -> terraseg-eval by point and, with --mesh, by face area. "coloured": the
#     mesh's colours; "uncoloured": the same scene sampled with --set color=none (no RGB fields);
#     "points": terraseg-synth's own coloured point cloud of the same scene (its --output LAS,
#     ASPRS codes), points only;
#   real: labelled files without colour (REAL_PLAIN) and with colour (REAL_RGB), points only.
# terraseg-infer runs once with its own choice (model.colour: auto; that run is also the row of the
# checkpoint it chose: the run is deterministic) and once with the other checkpoint (--checkpoint).
# Scores: weighted F1 over ground / building / tree (terraseg-eval; codes outside the class map
# are not scored). Prints one markdown table, then the medians per data kind and checkpoint.
# INFER_SET: extra terraseg-infer options of every run (e.g. "--set post.ground_components.floating=false").
# Usage: experiments/mesh_colour_compare.sh [BUILD_DIR] [OUT_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${1:-build}
OUT=${2:-experiments/out/mesh_colour_compare}
BIN="$BUILD/bin"
REAL=${REAL:-../shared/data/real}
TEST_SEEDS=${TEST_SEEDS:-"21 22 23"}
SIZE_M=${SIZE_M:-100}
DENSITY=${DENSITY:-10}
REAL_PLAIN=${REAL_PLAIN:-"montpellier/77055_627760.las toronto/ttp_2015.las"}
REAL_RGB=${REAL_RGB:-"regions/pyrenees_698000_6259242.las rgb/lidarprod_870000_6618000.las"}
INFER_SET=${INFER_SET:-}
CFG=configs/mesh-sum.yaml
[[ -f models/colour/model.yaml ]] || { echo "mesh_colour_compare: models/colour missing (experiments/mesh_colour.sh)" >&2; exit 1; }
mkdir -p "$OUT"
echo "machine: $(uptime)${INFER_SET:+; terraseg-infer $INFER_SET}"
wf1() { grep -E '^\| weighted avg' "$1" | sed -n "${2}p" | cut -d'|' -f5 | tr -d ' '; }
rows="$OUT/rows.tsv"
: > "$rows"
run_one() {  # run_one NAME INPUT MESH CK: infer (CK default, colour or auto) + eval; prints "used point face"
  local name=$1 in=$2 mesh=$3 ck=$4
  local pred="$OUT/${name}_$ck.las" ev="$OUT/${name}_$ck.eval.txt" log="$OUT/${name}_$ck.infer.txt"
  local c=() m=()
  [[ $ck != auto ]] && c=(--checkpoint "models/$ck")
  # shellcheck disable=SC2086
  nice -n 10 "$BIN/terraseg-infer" --input "$in" --output "$pred" "${c[@]}" --set threads=1 $INFER_SET > "$log" 2>&1
  [[ -n "$mesh" ]] && m=(--mesh-config "$CFG" --mesh "$mesh")
  "$BIN/terraseg-eval" --truth "$in" --pred "$pred" "${m[@]}" -q > "$ev"
  rm -f "$pred"
  local face=-
  [[ -n "$mesh" ]] && face=$(wf1 "$ev" 2)
  echo "$(basename "$(grep -m1 '^terraseg: checkpoint ' "$log" | cut -d' ' -f3)") $(wf1 "$ev" 1) $face"
}
score() {  # score NAME KIND INPUT [MESH]: terraseg-infer's own choice (auto), then the other checkpoint
  local name=$1 kind=$2 in=$3 mesh=${4:-}
  read -r used p f <<< "$(run_one "$name" "$in" "$mesh" auto)"
  printf '%s\t%s\t%s\t%s\t%s\t%s\n' "$name" "$kind" auto "$used" "$p" "$f" >> "$rows"
  printf '%s\t%s\t%s\t%s\t%s\t%s\n' "$name" "$kind" "$used" "$used" "$p" "$f" >> "$rows"
  local other=default
  [[ $used == default ]] && other=colour
  read -r u2 p f <<< "$(run_one "$name" "$in" "$mesh" "$other")"
  printf '%s\t%s\t%s\t%s\t%s\t%s\n' "$name" "$kind" "$other" "$u2" "$p" "$f" >> "$rows"
}
t0=$(date +%s)
for s in $TEST_SEEDS; do
  for st in aircraft uav; do
    d="$OUT/${st}_$s"
    mkdir -p "$d"
    [[ -s "$d/scene.ply" ]] || "$BIN/terraseg-synth" -q --style "$st" --seed "$s" --size-m "$SIZE_M" \
      --set mesh_labels=sum --output "$d/scene.las" --mesh "$d/scene.ply" > /dev/null
    "$BIN/terraseg-mesh-sample" -q --mesh-config "$CFG" "$d/scene.ply" "$d/coloured.las" --density "$DENSITY" > /dev/null
    "$BIN/terraseg-mesh-sample" -q --mesh-config "$CFG" "$d/scene.ply" "$d/uncoloured.las" --density "$DENSITY" \
      --set color=none > /dev/null
    score "${st}_${s}_coloured" "synthetic coloured" "$d/coloured.las" "$d/scene.ply"
    score "${st}_${s}_uncoloured" "synthetic uncoloured" "$d/uncoloured.las" "$d/scene.ply"
    score "${st}_${s}_points" "synthetic points" "$d/scene.las"
  done
done
for f in $REAL_PLAIN; do [[ -f "$REAL/$f" ]] && score "$(basename "$f" .las)" "real uncoloured" "$REAL/$f"; done
for f in $REAL_RGB; do [[ -f "$REAL/$f" ]] && score "$(basename "$f" .las)" "real coloured" "$REAL/$f"; done
echo
echo "| data | kind | checkpoint | used | point weighted F1 | face-area weighted F1 |"
echo "|---|---|---|---|---|---|"
awk -F'\t' '{printf "| %s | %s | %s | %s | %s | %s |\n", $1, $2, $3, $4, $5, $6}' "$rows"
echo
echo "medians of point weighted F1 (face-area in brackets) per kind; ratio colour/default:"
python3 - "$rows" <<'EOF'
import statistics, sys
rows = [l.rstrip("\n").split("\t") for l in open(sys.argv[1]) if l.strip()]
kinds = sorted({r[1] for r in rows})
for k in kinds:
    med = {}
    for ck in ("default", "colour", "auto"):
        p = [float(r[4]) for r in rows if r[1] == k and r[2] == ck]
        f = [float(r[5]) for r in rows if r[1] == k and r[2] == ck and r[5] != "-"]
        med[ck] = statistics.median(p)
        fs = f" ({statistics.median(f):.3f})" if f else ""
        print(f"  {k:22s} {ck:8s} n={len(p)} median {med[ck]:.3f}{fs} min {min(p):.3f}")
    print(f"  {k:22s} ratio colour/default {med['colour'] / med['default']:.3f}, auto/default {med['auto'] / med['default']:.3f}")
EOF
echo "total: $(( $(date +%s) - t0 )) s"
