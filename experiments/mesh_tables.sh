#!/usr/bin/env bash
# Table 1-3 analogue of the published study on a synthetic photogrammetric "new city" (issue 17).
# The city: labelled PLY meshes (SUM codes, coloured) of STYLE, seed FT_SEED = the fine-tuning part,
# seed TEST_SEED = the test part (seeds no training saw), sampled at DENSITY pts/m2 through the
# mesh path (terraseg-mesh-sample --mesh-config configs/mesh-sum.yaml).
#   Table 1: the pre-trained checkpoints as they are on the test part (models/default and
#            models/colour, which terraseg-infer picks for this coloured input).
#   Table 2: the rule-based annotation (terraseg-annotate, ground from the classification as
#            published, blue step active: the points have colour) of the fine-tuning part vs its truth.
#   Table 3: models/colour fine-tuned on the fine-tuning part's rule-based labels, model G frozen
#            (as published), EPOCHS x MAX_TILES tiles, one thread; tested on the test part.
# Per-class F1 / IoU tables by point (terraseg-eval) and the test part's face-area weighted F1.
# Usage: experiments/mesh_tables.sh [BUILD_DIR] [OUT_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${1:-build}
OUT=${2:-experiments/out/mesh_tables}
BIN="$BUILD/bin"
STYLE=${STYLE:-aircraft}
FT_SEED=${FT_SEED:-31}
TEST_SEED=${TEST_SEED:-32}
SIZE_M=${SIZE_M:-120}
DENSITY=${DENSITY:-10}
EPOCHS=${EPOCHS:-6}
MAX_TILES=${MAX_TILES:-48}
CFG=configs/mesh-sum.yaml
mkdir -p "$OUT"
echo "machine: $(uptime)"
t0=$(date +%s)
for part in ft test; do
  seed=$FT_SEED
  [[ $part == test ]] && seed=$TEST_SEED
  [[ -s "$OUT/$part.ply" ]] || "$BIN/terraseg-synth" -q --style "$STYLE" --seed "$seed" --size-m "$SIZE_M" \
    --set mesh_labels=sum --output "$OUT/${part}_synth.las" --mesh "$OUT/$part.ply" > /dev/null
  "$BIN/terraseg-mesh-sample" -q --mesh-config "$CFG" "$OUT/$part.ply" "$OUT/$part.las" --density "$DENSITY" > /dev/null
done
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
echo "== Table 1: pre-trained checkpoints on the test part ($STYLE seed $TEST_SEED, $DENSITY pts/m2)"
infer_eval t1_default models/default
infer_eval t1_colour models/colour
table "models/default (colour-blind):" "$OUT/eval_t1_default.txt"
table "models/colour (colour-aware, what terraseg-infer picks for coloured input):" "$OUT/eval_t1_colour.txt"
echo "== Table 2: rule-based annotation of the fine-tuning part ($STYLE seed $FT_SEED), blue step active"
nice -n 10 "$BIN/terraseg-annotate" --quiet --input "$OUT/ft.las" --output "$OUT/ft_annotated.las" \
  --ground-from-classification --explain > "$OUT/annotate.txt"
grep -E '^annotate:|blue' "$OUT/annotate.txt" | head -3
"$BIN/terraseg-eval" --truth "$OUT/ft.las" --pred "$OUT/ft_annotated.las" -q > "$OUT/eval_t2.txt"
table "annotation vs truth:" "$OUT/eval_t2.txt"
echo "== Table 3: models/colour fine-tuned on the annotation, G frozen ($EPOCHS x $MAX_TILES tiles)"
[[ -s "$OUT/ft.h5" ]] || nice -n 10 "$BIN/terraseg-prepare" -q --set rotations=2 --output "$OUT/ft.h5" \
  "$OUT/ft_annotated.las" > /dev/null
[[ -f "$OUT/run/last/model.yaml" ]] || nice -n 10 "$BIN/terraseg-train" --data "$OUT/ft.h5" --output "$OUT/run" \
  --init models/colour --config experiments/pretrain.yaml --freeze ground --set "epochs=$EPOCHS" \
  --set "max_tiles_per_epoch=$MAX_TILES" --set threads=1 --set "blind_features=[]" -q
infer_eval t3 "$OUT/run/last"
table "fine-tuned (G frozen), last epoch:" "$OUT/eval_t3.txt"
wf() { grep -E '^\| weighted avg' "$1" | sed -n "${2}p" | cut -d'|' -f5 | tr -d ' '; }
echo "summary (weighted F1 by point / by face area on the test part):"
echo "  Table 1 models/default  $(wf "$OUT/eval_t1_default.txt" 1) / $(wf "$OUT/eval_t1_default.txt" 2)"
echo "  Table 1 models/colour   $(wf "$OUT/eval_t1_colour.txt" 1) / $(wf "$OUT/eval_t1_colour.txt" 2)"
echo "  Table 2 annotation      $(wf "$OUT/eval_t2.txt" 1) (fine-tuning part)"
echo "  Table 3 fine-tuned      $(wf "$OUT/eval_t3.txt" 1) / $(wf "$OUT/eval_t3.txt" 2)"
echo "total: $(( $(date +%s) - t0 )) s"
