#!/usr/bin/env bash
# Step 0 of the post-processing (post.ground_hybrid, on by default: the PMF decides the ground on tiles in
# the density band [min_density file, max_density tile), model G keeps its confident ground and, on tiles
# where it agrees with the filter (the gate, veto_max_rejected), vetoes the filter's ground it is sure of).
# One command, one run, all against the same build and checkpoint:
#   1. ISPRS total ground error (terraseg-eval --ground-errors) of the default terraseg-infer output beside
#      the project's own PMF (terraseg-annotate, ground.filter.method=pmf, configs/annotate.yaml), model G
#      alone (post.ground_hybrid.enabled=false) and the hybrid without the gate (veto on every tile /
#      no veto), with the acceptance check of issue 13 (<= 11% / <= 4%, and <= the PMF);
#   2. ground / building / tree / weighted F1 (terraseg-eval, classes with >= 2,000 truth points) of the
#      default against model G alone on data the default never saw (montpellier/77055_627760, the east
#      half of sparse/: terraseg-crop --half east) and on region files it was trained on, with the file's
#      density (the summary's "file ... pts/m^2 of occupied 5 m cells": files below min_density are left
#      to G) and whether the output is byte-identical; where it is not, the two ungated variants too, and
#      on every file whose density was measured, the hybrid without the band (min_density 0, max_density 5)
#      (and on ISPRS the hybrid with terraseg-annotate's PMF settings instead of its own);
#   3. byte-identity of the default with model G only on the denser region files.
#   bash experiments/ground_hybrid.sh > experiments/logs/ground_hybrid.txt
# Env: BIN (build/bin), CKPT (models/default), REAL (../shared/data/real), OUT (experiments/out/ground_hybrid)
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${BIN:-build/bin}
CKPT=${CKPT:-models/default}
REAL=${REAL:-../shared/data/real}
OUT=${OUT:-experiments/out/ground_hybrid}
mkdir -p "$OUT"
echo "# $(date -u +%FT%TZ) checkpoint $CKPT, git $(git rev-parse --short HEAD)$(git diff --quiet HEAD -- infer || echo ' + uncommitted infer/'), load: $(uptime | sed 's/.*load average: //')"
H=post.ground_hybrid
declare -A VAR=(
  [default]=""
  [g_only]="--set $H.enabled=false"
  [veto_all]="--set $H.veto_max_rejected=1"
  [no_veto]="--set $H.p_reject=0"
  [annotate_pmf]="--set $H.pmf.cell_size=1 --set $H.pmf.slope=0.5"
  [no_band]="--set $H.min_density=0 --set $H.max_density=5"
)
infer() {  # infer IN OUT VARIANT -> prints the summary's ground hybrid line
  # shellcheck disable=SC2086
  "$BIN/terraseg-infer" --summary -c "$CKPT" -i "$1" -o "$2" ${VAR[$3]} 2>&1 | grep -o 'ground hybrid changed [^,]*' | head -1 || true
}
ground_errors() {  # truth pred -> "total [type I, type II]"
  "$BIN/terraseg-eval" -q --truth "$1" --pred "$2" --ground-errors | tail -1 |
    awk -F'|' '{gsub(/ /,""); printf "%s [%s, %s]", $6, $4, $5}'
}

echo "## ISPRS total ground error (%) [type I, type II]"
echo "| sample | default terraseg-infer | project PMF (terraseg-annotate) | model G only (hybrid off) | hybrid, veto on every tile | hybrid, no veto | hybrid with terraseg-annotate's PMF settings (1 m, slope 0.5) | default <= PMF | acceptance |"
echo "|---|---|---|---|---|---|---|---|---|"
for s in samp11 samp12; do
  in="$REAL/isprs/$s.las"
  "$BIN/terraseg-annotate" --quiet --input "$in" --output "$OUT/$s.pmf.las" --set ground.filter.method=pmf
  pmf=$(ground_errors "$in" "$OUT/$s.pmf.las")
  row=()
  for v in default g_only veto_all no_veto annotate_pmf; do
    infer "$in" "$OUT/$s.$v.las" "$v" > /dev/null
    row+=("$(ground_errors "$in" "$OUT/$s.$v.las")")
  done
  bar=$([[ $s == samp11 ]] && echo 11 || echo 4)
  d=${row[0]%% *} p=${pmf%% *}
  le=$(awk -v a="$d" -v b="$p" 'BEGIN{print (a <= b) ? "yes" : "no"}')
  ok=$(awk -v a="$d" -v b="$bar" 'BEGIN{print (a <= b) ? "yes (<= " b "%)" : "no (> " b "%)"}')
  echo "| $s | ${row[0]} | $pmf | ${row[1]} | ${row[2]} | ${row[3]} | ${row[4]} | $le | $ok |"
done
echo

echo "## F1 (terraseg-eval), default vs model G only"
echo "| file | seen in training | file density (pts/m^2, occupied 5 m cells) | variant | ground F1 | building F1 | tree F1 | weighted F1 | identical to G only |"
echo "|---|---|---|---|---|---|---|---|---|"
"$BIN/terraseg-crop" -q --input "$REAL/sparse/semis_2021_0382_6565.las" --output "$OUT/sparse_east.las" --half east
FILES=(
  "$REAL/montpellier/77055_627760.las:no (validation tile)"
  "$OUT/sparse_east.las:no (test half)"
  "$REAL/toronto/ttp_2015.las:yes"
  "$REAL/regions/savoie_semis_2022_0906_6665.las:yes"
  "$REAL/regions/pyrenees_698000_6259242.las:yes"
  "$REAL/regions/mississippi_mvk_thin_usft.las:no (no training tile)"
  "$REAL/regions/warsaw_small.las:yes"
  "$REAL/rgb/sample_c.las:yes"
  "$REAL/rgb/autzen_trim.las:no (ground-only labels)"
)
score() {  # truth pred name variant density same
  "$BIN/terraseg-eval" -q --truth "$1" --pred "$2" --json "$2.json" > /dev/null
  python3 - "$2.json" "$3" "$4" "$5" "$6" "$7" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
c = d["classes"]
f = lambda k: f'{c[k]["f1-score"]:.3f}' if k in c and c[k]["# points"] >= 2000 else "—"
print(f'| {sys.argv[2]} | {sys.argv[3]} | {sys.argv[4]} | {sys.argv[5]} | {f("ground")} | {f("building")} | {f("tree")} | {d["weighted avg"]["f1-score"]:.3f} | {sys.argv[6]} |')
PY
}
for e in "${FILES[@]}"; do
  in=${e%%:*} seen=${e#*:}
  n=$(basename "$in" .las)
  line=$(infer "$in" "$OUT/$n.default.las" default)
  dens=$(echo "$line" | sed -n 's/.*(file \([0-9.]*\) pts.*/\1/p')
  dens=${dens:+$(printf '%.2f' "$dens")}
  infer "$in" "$OUT/$n.g_only.las" g_only > /dev/null
  score "$in" "$OUT/$n.g_only.las" "$n" "$seen" "${dens:-not measured}" "model G only" ""
  same=no
  cmp -s "$OUT/$n.g_only.las" "$OUT/$n.default.las" && same=yes
  score "$in" "$OUT/$n.default.las" "$n" "$seen" "${dens:-not measured}" "default" "$same"
  vs=()
  [[ $same == no ]] && vs=(veto_all no_veto)
  [[ -n $dens ]] && vs+=(no_band)  # the filter's raster was built: what the density band changes
  for v in "${vs[@]}"; do
    infer "$in" "$OUT/$n.$v.las" "$v" > /dev/null
    score "$in" "$OUT/$n.$v.las" "$n" "$seen" "${dens:-not measured}" "hybrid, ${v/_/ }" ""
  done
done
echo
echo "## Denser region files (bounding box >= max_density: the filter runs per tile, only on tiles below it)"
echo "| file | default byte-identical to model G only |"
echo "|---|---|"
for f in regions/corsica_1216477_6051706 delft/ahn3_delft_2 rgb/lidarprod_870000_6618000 stbarth/stbarth_100m \
         montpellier_dense/mnx_bat montpellier_dense/mnx_bridge montpellier_dense/mnx_crop_1 montpellier_dense/mnx_crop_2; do
  n=$(basename "$f")
  infer "$REAL/$f.las" "$OUT/$n.default.las" default > /dev/null
  infer "$REAL/$f.las" "$OUT/$n.g_only.las" g_only > /dev/null
  cmp -s "$OUT/$n.default.las" "$OUT/$n.g_only.las" && same=yes || same=no
  echo "| $n | $same |"
  rm -f "$OUT/$n".*.las
done
rm -f "$OUT"/*.las "$OUT"/*.json
