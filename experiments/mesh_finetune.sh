#!/usr/bin/env bash
# Fine-tuning on labelled photogrammetric meshes (issue 17), a small-budget
# Table 3 analogue on synthetic city meshes:
#   1. terraseg-synth --mesh: labelled PLY meshes (SUM codes) of aircraft- and
#      UAV-style scenes; training seeds TRAIN_SEEDS, validation seed VAL_SEED;
#   2. terraseg-prepare straight from the meshes (--mesh-config configs/mesh-sum.yaml:
#      face labels -> classification), so no intermediate point file;
#   3. terraseg-train --init models/default --freeze ground (model S fine-tuned,
#      G kept; FREEZE=none trains both), EPOCHS epochs of at most MAX_TILES tiles, one thread, nice 10;
#      BLIND: blind_features for the run; with --init the trainer keeps the
#      checkpoint's feature normalisation, so from the colour-blind default this
#      does not make the model see colour (experiments/RESULTS.md, "Labelled meshes");
#   4. both checkpoints through experiments/mesh_labelled_roundtrip.sh on test
#      seeds TEST_SEEDS of both styles (never trained on): scores by point and
#      by face area.
# Usage: experiments/mesh_finetune.sh [BUILD_DIR] [OUT_DIR]   (log: OUT_DIR/log.txt)
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${1:-build}
OUT=${2:-experiments/out/mesh_finetune}
BIN="$BUILD/bin"
TRAIN_SEEDS=${TRAIN_SEEDS:-"101 102"}
VAL_SEED=${VAL_SEED:-104}
TEST_SEEDS=${TEST_SEEDS:-"21"}
SIZE_M=${SIZE_M:-100}
DENSITY=${DENSITY:-10}
EPOCHS=${EPOCHS:-6}
MAX_TILES=${MAX_TILES:-60}
BLIND=${BLIND-r,g,b,has_colour}
TAG=${TAG:-blind}
FREEZE=${FREEZE:-ground}
CFG=configs/mesh-sum.yaml
mkdir -p "$OUT"
mesh() {  # mesh STYLE SEED OUT.ply
  [[ -s "$3" ]] || "$BIN/terraseg-synth" -q --style "$1" --seed "$2" --size-m "$SIZE_M" --set mesh_labels=sum \
    --output "${3%.ply}.las" --mesh "$3" > /dev/null
}
prep() {  # prep OUT.h5 MESH...
  local out=$1; shift
  [[ -s "$out" ]] || "$BIN/terraseg-prepare" -q --mesh-config "$CFG" --set rotations=1 --output "$out" "$@" \
    > "$out.txt"
}
t0=$(date +%s)
train=()
for s in $TRAIN_SEEDS; do
  for st in aircraft uav; do
    mesh "$st" "$s" "$OUT/train_${st}_$s.ply"
    prep "$OUT/train_${st}_$s.h5" "$OUT/train_${st}_$s.ply"
    train+=(--data "$OUT/train_${st}_$s.h5")
  done
done
mesh aircraft "$VAL_SEED" "$OUT/val_aircraft.ply"
mesh uav "$VAL_SEED" "$OUT/val_uav.ply"
prep "$OUT/val.h5" "$OUT/val_aircraft.ply" "$OUT/val_uav.ply"
echo "data: $(( $(date +%s) - t0 )) s"
blind="[${BLIND}]"
t1=$(date +%s)
run="$OUT/run_$TAG"
[[ -f "$run/last/model.yaml" ]] || nice -n 10 "$BIN/terraseg-train" "${train[@]}" --val "$OUT/val.h5" \
  --output "$run" --init models/default --config experiments/pretrain.yaml --stage both --freeze "$FREEZE" \
  --set epochs="$EPOCHS" --set max_tiles_per_epoch="$MAX_TILES" --set threads=1 --set "blind_features=$blind" -q
echo "train ($TAG, freeze $FREEZE, blind_features $blind): $(( $(date +%s) - t1 )) s"
for s in $TEST_SEEDS; do
  for st in aircraft uav; do
    for ck in default "$TAG"; do
      dir="$OUT/test_${st}_${s}_$ck"
      ckpt=models/default
      [[ "$ck" != default ]] && ckpt="$run/last"
      [[ -s "$dir.txt" ]] || CHECKPOINT="$ckpt" SEED="$s" STYLE="$st" SIZE_M="$SIZE_M" DENSITY="$DENSITY" \
        nice -n 10 bash experiments/mesh_labelled_roundtrip.sh "$BUILD" "$dir" > "$dir.txt" 2>&1
      echo "test $st seed $s checkpoint $ck: $(grep -E '^\| weighted avg' "$dir.txt" | head -1 | cut -d'|' -f5) point weighted F1," \
        "$(grep -E '^\| weighted avg' "$dir.txt" | tail -1 | cut -d'|' -f5) face-area weighted F1," \
        "$(grep -E '^face-area accuracy' "$dir.txt")"
    done
  done
done
echo "total: $(( $(date +%s) - t0 )) s"
