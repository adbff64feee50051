#!/usr/bin/env bash
# Table 1-3 analogue of the published study on a synthetic photogrammetric "new city" (issue 17).
# The city: labelled PLY meshes (SUM codes, coloured) of STYLE, sampled at DENSITY pts/m2 through the
# mesh path (terraseg-mesh-sample --mesh-config configs/mesh-sum.yaml); its parts are seeds no training
# of models/default or models/colour saw (experiments/mesh_colour.sh: 101-141 train, 105 validation;
# mesh_colour_compare.sh tests 21, 22):
#   FT_SEEDS  the three fine-tuning cities (published: STTC, Boston, Syracuse),
#   VAL_SEED  the validation city that picks the fine-tuned epoch,
#   TEST_SEED the test city (only scored, never used to choose anything).
#   Table 1: the pre-trained checkpoints as they are on the test city: models/default (colour-blind,
#            trained on real LiDAR: the published "pre-trained on other data") and COLOUR (models/colour,
#            which terraseg-infer picks for this coloured input). "G-frozen ceiling": the weighted F1 of
#            a checkpoint's predictions with every building/tree confusion set right, the most that
#            fine-tuning S alone can reach.
#   Table 2: the rule-based annotation of each fine-tuning city (terraseg-annotate, ground from the
#            classification as published, ANNOTATE_CFG = configs/annotate-mesh.yaml: excess green
#            colour rule) vs its truth, and the published blue < 60 rule beside it; then the "hand
#            correction": the truth stands in for the labeller, and the points it changes are counted.
#   Table 3: each Table 1 checkpoint fine-tuned with G frozen (as published) on the three CORRECTED
#            cities, EPOCHS x MAX_TILES tiles at LR, one thread, BLIND as models/colour (colour seen;
#            from models/default the trainer unblinds r, g, b, has_colour with zero first-layer
#            weights); the epoch with the best validation-city weighted F1 (terraseg-train --val,
#            run/best) is tested. Extra rows: models/default fine-tuned the same way on the raw rule
#            labels (what the correction is worth) and, with FULL=1, COLOUR with G trained too
#            (--freeze none; not the published recipe: what G costs when it stays frozen).
# Per-class F1 / IoU tables by point (terraseg-eval) and the test city's face-area weighted F1.
# Usage: experiments/mesh_tables.sh [BUILD_DIR] [OUT_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${1:-build}
OUT=${2:-experiments/out/mesh_tables}
BIN="$BUILD/bin"
STYLE=${STYLE:-aircraft}
FT_SEEDS=${FT_SEEDS:-"31 33 34"}
VAL_SEED=${VAL_SEED:-35}
TEST_SEED=${TEST_SEED:-32}
SIZE_M=${SIZE_M:-120}
DENSITY=${DENSITY:-10}
EPOCHS=${EPOCHS:-12}
MAX_TILES=${MAX_TILES:-192}
FULL=${FULL:-1}  # 1: also the extra row with G and S fine-tuned (not the published recipe)
LR=${LR:-0.001}
COLOUR=${COLOUR:-models/colour}
BLIND=${BLIND:-"[multi_return, not_last_return, has_returns]"}  # those of models/colour: colour is seen
ANNOTATE_CFG=${ANNOTATE_CFG:-configs/annotate-mesh.yaml}
CFG=configs/mesh-sum.yaml
mkdir -p "$OUT"
echo "machine: $(uptime)"
echo "city: $STYLE ${SIZE_M} m at $DENSITY pts/m2; fine-tuning seeds $FT_SEEDS, validation $VAL_SEED, test $TEST_SEED"
t0=$(date +%s)
city() {  # city NAME SEED: labelled mesh NAME.ply, sampled to NAME.las (truth classification)
  [[ -s "$OUT/$1.ply" ]] || "$BIN/terraseg-synth" -q --style "$STYLE" --seed "$2" --size-m "$SIZE_M" \
    --set mesh_labels=sum --output "$OUT/${1}_synth.las" --mesh "$OUT/$1.ply" > /dev/null
  [[ -s "$OUT/$1.las" ]] || "$BIN/terraseg-mesh-sample" -q --mesh-config "$CFG" "$OUT/$1.ply" "$OUT/$1.las" \
    --density "$DENSITY" > /dev/null
}
for s in $FT_SEEDS; do city "ft$s" "$s"; done
city val "$VAL_SEED"
city test "$TEST_SEED"
table() {  # table TITLE EVAL_FILE: the point table (first one) of terraseg-eval's output
  echo "$1"
  awk '/^\|/ {print} /^$/ && n++ >= 1 {exit}' "$2" | sed -n '1,7p'
  echo
}
infer_eval() {  # infer_eval NAME CHECKPOINT
  nice -n 10 "$BIN/terraseg-infer" --input "$OUT/test.las" --output "$OUT/pred_$1.las" --checkpoint "$2" \
    --set threads=1 -q
  "$BIN/terraseg-eval" --truth "$OUT/test.las" --pred "$OUT/pred_$1.las" --mesh-config "$CFG" \
    --mesh "$OUT/test.ply" -q > "$OUT/eval_$1.txt"
}
confusion() {  # confusion EVAL_FILE: the point confusion matrix, rows truth g b t, columns g b t unlabelled
  awk -F'|' '/truth \\ predicted/ {on = 1; next} on && /^\| (ground|building|tree) / {
      printf "%s%s %s %s %s", (r ? "  " : ""), $3 + 0, $4 + 0, $5 + 0, $6 + 0; if (++r == 3) exit }' "$1"
}
changed() {  # changed EVAL_FILE: "points off the diagonal / scored points" of the point confusion matrix
  awk -F'|' '/truth \\ predicted/ {on = 1; next} on && /^\| (ground|building|tree) / {
      for (c = 3; c <= 6; ++c) { n += $c; if (c != r + 3) d += $c } if (++r == 3) { print d, n; exit } }' "$1"
}
ceiling() {  # ceiling EVAL_FILE: weighted F1 with the building/tree confusions set right
  confusion "$1" | awk '{ for (i = 0; i < 12; ++i) m[i] = $(i + 1)  # m[4 * truth + predicted]
    m[5] += m[6]; m[6] = 0; m[10] += m[9]; m[9] = 0
    for (k = 0; k < 3; ++k) { row = 0; col = 0
      for (j = 0; j < 4; ++j) row += m[4 * k + j]
      for (j = 0; j < 3; ++j) col += m[4 * j + k]
      f = m[5 * k] > 0 ? 2 * m[5 * k] / (row + col) : 0; s += f * row; n += row }
    printf "%.3f\n", s / n }'
}
wf() { grep -E '^\| weighted avg' "$1" | sed -n "${2}p" | cut -d'|' -f5 | tr -d ' '; }
f1s() { awk -F'|' '/^\| (ground|building|tree) / && n++ < 3 {gsub(/ /, "", $5); printf "%s%s", (n > 1 ? " / " : ""), $5}' "$1"; }

echo "== Table 1: pre-trained checkpoints on the test city ($STYLE seed $TEST_SEED)"
infer_eval t1_default models/default
infer_eval t1_colour "$COLOUR"
table "models/default (colour-blind):" "$OUT/eval_t1_default.txt"
table "$COLOUR (colour-aware, what terraseg-infer picks for coloured input):" \
  "$OUT/eval_t1_colour.txt"
for m in default colour; do
  echo "t1_$m confusion (rows truth ground/building/tree, columns predicted ground/building/tree/unlabelled):" \
    "$(confusion "$OUT/eval_t1_$m.txt"); G-frozen ceiling $(ceiling "$OUT/eval_t1_$m.txt")"
done
echo

echo "== Table 2: rule-based annotation of the fine-tuning cities, ground from the classification"
truths=() raws=() pubs=()
for s in $FT_SEEDS; do
  for rule in mesh published; do
    c=(--config "$ANNOTATE_CFG")
    [[ $rule == published ]] && c=()
    nice -n 10 "$BIN/terraseg-annotate" --quiet "${c[@]}" --input "$OUT/ft$s.las" \
      --output "$OUT/ft${s}_$rule.las" --ground-from-classification --explain > "$OUT/annotate_${s}_$rule.txt"
    "$BIN/terraseg-eval" --truth "$OUT/ft$s.las" --pred "$OUT/ft${s}_$rule.las" -q > "$OUT/eval_t2_${s}_$rule.txt"
  done
  truths+=(--truth "$OUT/ft$s.las")
  raws+=(--pred "$OUT/ft${s}_mesh.las")
  pubs+=(--pred "$OUT/ft${s}_published.las")
  echo "seed $s: $ANNOTATE_CFG weighted F1 $(wf "$OUT/eval_t2_${s}_mesh.txt" 1) (ground / building / tree" \
    "$(f1s "$OUT/eval_t2_${s}_mesh.txt")); published blue < 60: $(wf "$OUT/eval_t2_${s}_published.txt" 1)" \
    "($(f1s "$OUT/eval_t2_${s}_published.txt"))"
done
grep -E '^\| 2 ' "$OUT/annotate_${FT_SEEDS%% *}_mesh.txt" "$OUT/annotate_${FT_SEEDS%% *}_published.txt" | sed 's/^[^:]*://'
"$BIN/terraseg-eval" "${truths[@]}" "${raws[@]}" -q > "$OUT/eval_t2.txt"
"$BIN/terraseg-eval" "${truths[@]}" "${pubs[@]}" -q > "$OUT/eval_t2_published.txt"
table "the three cities, $ANNOTATE_CFG vs truth:" "$OUT/eval_t2.txt"
table "the three cities, published rules (blue < 60) vs truth:" "$OUT/eval_t2_published.txt"
# The colour rule on real coloured data: rgb/lidarprod (aerial LiDAR with orthophoto colour; ground and
# building classified, the rest class 1, scored here as tree: a proxy, class 1 is mostly vegetation).
LIDARPROD=${LIDARPROD:-../shared/data/real/rgb/lidarprod_870000_6618000.las}
if [[ -s "$LIDARPROD" ]]; then
  printf 'tree: [1, 3, 4, 5]\n' > "$OUT/one_is_tree.yaml"
  for rule in mesh published; do
    c=(--config "$ANNOTATE_CFG")
    [[ $rule == published ]] && c=()
    nice -n 10 "$BIN/terraseg-annotate" --quiet "${c[@]}" --input "$LIDARPROD" --output "$OUT/lidarprod_$rule.las" \
      --ground-from-classification
    "$BIN/terraseg-eval" --truth "$LIDARPROD" --pred "$OUT/lidarprod_$rule.las" --classes "$OUT/one_is_tree.yaml" \
      -q > "$OUT/eval_lidarprod_$rule.txt"
  done
  echo "real rgb/lidarprod (class 1 scored as tree): $ANNOTATE_CFG weighted F1 $(wf "$OUT/eval_lidarprod_mesh.txt" 1)" \
    "($(f1s "$OUT/eval_lidarprod_mesh.txt")); published blue < 60: $(wf "$OUT/eval_lidarprod_published.txt" 1)" \
    "($(f1s "$OUT/eval_lidarprod_published.txt"))"
else
  echo "real rgb/lidarprod: $LIDARPROD absent, skipped"
fi
read -r nchanged nscored < <(changed "$OUT/eval_t2.txt")
ignored=$(grep -oE '\(([0-9]+) truth points ignored' "$OUT/eval_t2.txt" | grep -oE '[0-9]+' | head -1)
echo "correction (truth for the annotation): $nchanged of $nscored scored points changed" \
  "($(awk -v a="$nchanged" -v b="$nscored" 'BEGIN {printf "%.1f", 100 * a / b}')%; published ~10%);" \
  "${ignored:-0} points of other truth classes (cars, water) are left out of training"
echo

echo "== Table 3: fine-tuned from each Table 1 checkpoint, $EPOCHS x $MAX_TILES tiles, lr $LR, best epoch on seed $VAL_SEED"
prep() {  # prep OUT.h5 INPUT...
  local o=$1; shift
  [[ -s "$o" ]] || nice -n 10 "$BIN/terraseg-prepare" -q --set rotations=2 --output "$o" "$@" > /dev/null
}
# One store per city: the cities share their coordinates, so one terraseg-prepare call (one scene)
# would lay them on top of each other.
prep "$OUT/val.h5" "$OUT/val.las"
declare -A stores=([corrected]="" [raw]="")
for s in $FT_SEEDS; do
  prep "$OUT/ft${s}_corrected.h5" "$OUT/ft$s.las"
  prep "$OUT/ft${s}_raw.h5" "$OUT/ft${s}_mesh.las"
  stores[corrected]+=" --data $OUT/ft${s}_corrected.h5"
  stores[raw]+=" --data $OUT/ft${s}_raw.h5"
done
finetune() {  # finetune NAME INIT FREEZE LABELS (corrected|raw): run in OUT/run_NAME, tested as t3_NAME
  local t=$(date +%s) data
  read -r -a data <<< "${stores[$4]}"
  [[ -f "$OUT/run_$1/best/model.yaml" ]] || nice -n 10 "$BIN/terraseg-train" "${data[@]}" \
    --val "$OUT/val.h5" --output "$OUT/run_$1" --init "$2" --config experiments/pretrain.yaml \
    --freeze "$3" --set "epochs=$EPOCHS" --set "max_tiles_per_epoch=$MAX_TILES" --set "lr=$LR" \
    --set threads=1 --set "blind_features=$BLIND" -q
  echo "$1 (from $2, freeze $3, $4 labels): $(( $(date +%s) - t )) s; validation weighted F1 by epoch:" \
    "$(awk -F, 'NR > 1 {printf "%s%s", (NR > 2 ? " " : ""), $6}' "$OUT/run_$1/log.csv");" \
    "best epoch $(grep -E '^epoch:' "$OUT/run_$1/best/model.yaml" | tr -dc 0-9)"
  infer_eval "t3_$1" "$OUT/run_$1/best"
}
finetune default_corrected models/default ground corrected
finetune colour_corrected "$COLOUR" ground corrected
finetune default_raw models/default ground raw
[[ $FULL == 1 ]] && finetune colour_full "$COLOUR" none corrected
echo
table "Table 3: models/default fine-tuned on the corrected labels, G frozen:" "$OUT/eval_t3_default_corrected.txt"
table "Table 3: $COLOUR fine-tuned on the corrected labels, G frozen:" "$OUT/eval_t3_colour_corrected.txt"
table "extra: models/default fine-tuned on the raw rule labels, G frozen:" "$OUT/eval_t3_default_raw.txt"
[[ $FULL == 1 ]] && table "extra: $COLOUR with G and S fine-tuned on the corrected labels:" \
  "$OUT/eval_t3_colour_full.txt"

row() { printf '  %-52s %s / %s\n' "$1" "$(wf "$OUT/eval_$2.txt" 1)" "$(wf "$OUT/eval_$2.txt" 2)"; }
echo "summary (weighted F1 by point / by face area on the test city, seed $TEST_SEED):"
row "Table 1 models/default" t1_default
row "Table 1 $COLOUR" t1_colour
echo "  G-frozen ceilings: models/default $(ceiling "$OUT/eval_t1_default.txt"), $COLOUR $(ceiling "$OUT/eval_t1_colour.txt")"
echo "  Table 2 annotation (3 cities, vs truth)              $(wf "$OUT/eval_t2.txt" 1); published rules $(wf "$OUT/eval_t2_published.txt" 1)"
row "Table 3 from models/default, corrected, G frozen" t3_default_corrected
row "Table 3 from $COLOUR, corrected, G frozen" t3_colour_corrected
row "extra: from models/default, raw rule labels" t3_default_raw
[[ $FULL == 1 ]] && row "extra: from $COLOUR, corrected, G and S trained" t3_colour_full
echo "total: $(( $(date +%s) - t0 )) s; machine at the end: $(uptime)"
