#!/usr/bin/env bash
# The colour-aware checkpoint models/colour (issue 17): models/default fine-tuned with colour as an
# input on coloured synthetic photogrammetry, plus the real LiDAR models/default was trained on (with
# and without colour) so that real data and has_colour = 0 stay familiar.
#   1. terraseg-synth --mesh: labelled PLY meshes (SUM codes, face and vertex colours) of aircraft-
#      and UAV-style scenes, training seeds TRAIN_SEEDS (each style sampled at 10 and 20 pts/m2 by
#      turns from seed to seed),
#      plus UAV-style meshes only of UAV_SEEDS (default none; same density rule),
#      validation seeds VAL_SEEDS (both styles, 10 pts/m2); the test seeds of
#      experiments/mesh_colour_compare.sh (21, 22, 23) and mesh_tables.sh (31, 32) are not among them;
#   2. terraseg-prepare straight from the meshes (--mesh-config configs/mesh-sum.yaml), and the real
#      stores: with CROSS (default experiments/out/cross_region) those of experiments/cross_region.sh's
#      fold "all", the training data of models/default (experiments/train_default.sh; it holds out
#      montpellier 77055_627760 and the east half of sparse/), prepared there if missing; with CROSS=""
#      only the montpellier tiles of experiments/pretrain.sh (not 77055_627760);
#   3. terraseg-train --init INIT (default models/default) --freeze none with blind_features BLIND (default: the
#      return features, blind as in the default): the trainer gives the default's other blind features,
#      r, g, b, has_colour, fresh normalisation and zero input weights, so the run starts as the
#      colour-blind model and learns colour (train/trainer.hpp unblind_features); EPOCHS epochs of at
#      most MAX_TILES tiles, one thread, nice 10;
#   4. INSTALL=1: the best epoch on the validation meshes becomes models/colour.
# Usage: experiments/mesh_colour.sh [BUILD_DIR] [OUT_DIR]   (log: stdout; the run's log.csv in OUT_DIR/run)
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${1:-build}
OUT=${2:-experiments/out/mesh_colour}
BIN="$BUILD/bin"
REAL=${REAL:-../shared/data/real}
TRAIN_SEEDS=${TRAIN_SEEDS:-"101 102 103 104"}
UAV_SEEDS=${UAV_SEEDS:-}
VAL_SEEDS=${VAL_SEEDS:-105}
SIZE_M=${SIZE_M:-100}
EPOCHS=${EPOCHS:-5}
MAX_TILES=${MAX_TILES:-64}
LR=${LR:-0.002}
STOP_AFTER=${STOP_AFTER:-0}
INIT=${INIT:-models/default}
BLIND=${BLIND:-"[multi_return, not_last_return, has_returns]"}
CROSS=${CROSS-experiments/out/cross_region}
mkdir -p "$OUT"
sed 's/^density: .*/density: 10/' configs/mesh-sum.yaml > "$OUT/mesh-sum-10.yaml"
mesh() {  # mesh STYLE SEED OUT.ply
  [[ -s "$3" ]] || "$BIN/terraseg-synth" -q --style "$1" --seed "$2" --size-m "$SIZE_M" --set mesh_labels=sum \
    --output "${3%.ply}.las" --mesh "$3" > /dev/null
}
prep() {  # prep OUT.h5 MESH_CONFIG INPUT...
  local out=$1 cfg=$2; shift 2
  local mc=()
  [[ -n "$cfg" ]] && mc=(--mesh-config "$cfg")
  [[ -s "$out" ]] || nice -n 10 "$BIN/terraseg-prepare" -q "${mc[@]}" --set rotations=1 --output "$out" "$@" > "$out.txt"
}
t0=$(date +%s)
train=()
k=0
styles() {  # the styles of training seed $1
  for s in $TRAIN_SEEDS; do [[ $s == "$1" ]] && { echo aircraft uav; return; }; done
  echo uav
}
for s in $TRAIN_SEEDS $UAV_SEEDS; do
  for st in $(styles "$s"); do
    cfg=configs/mesh-sum.yaml
    (( (k + k / 2) % 2 == 0 )) && cfg="$OUT/mesh-sum-10.yaml"  # each style: 10 and 20 by turns over the seeds
    k=$((k + 1))
    mesh "$st" "$s" "$OUT/train_${st}_$s.ply"
    prep "$OUT/train_${st}_$s.h5" "$cfg" "$OUT/train_${st}_$s.ply"
    train+=(--data "$OUT/train_${st}_$s.h5")
  done
done
if [[ -n "$CROSS" ]]; then
  nice -n 10 env BIN="$BIN" REAL="$REAL" STEPS=prepare FOLDS=all bash experiments/cross_region.sh "$CROSS" > /dev/null
  read -r -a real_stores < "$CROSS/foldall/train_stores.txt"
  train+=("${real_stores[@]}")
else
  mtp=()
  for f in "$REAL"/montpellier/*.las; do [[ "$(basename "$f" .las)" == 77055_627760 ]] || mtp+=("$f"); done
  if (( ${#mtp[@]} )); then
    prep "$OUT/train_montpellier.h5" "" "${mtp[@]}"
    train+=(--data "$OUT/train_montpellier.h5")
  fi
fi
val=()
for s in $VAL_SEEDS; do
  for st in aircraft uav; do
    mesh "$st" "$s" "$OUT/val_${st}_$s.ply"
    val+=("$OUT/val_${st}_$s.ply")
  done
done
prep "$OUT/val.h5" "$OUT/mesh-sum-10.yaml" "${val[@]}"
echo "data: $(( $(date +%s) - t0 )) s, $(( ${#train[@]} / 2 )) training stores (${train[*]})"
t1=$(date +%s)
run="$OUT/run"
resume=()
[[ -f "$run/last/trainer_state.yaml" ]] && resume=(--resume)
nice -n 10 "$BIN/terraseg-train" "${train[@]}" --val "$OUT/val.h5" --output "$run" --init "$INIT" \
  --config experiments/pretrain.yaml --stage both --freeze none --set "epochs=$EPOCHS" \
  --set "max_tiles_per_epoch=$MAX_TILES" --set "lr=$LR" --set "stop_after=$STOP_AFTER" --set threads=1 --set "blind_features=$BLIND" "${resume[@]}"
echo "train: $(( $(date +%s) - t1 )) s"
cat "$run/log.csv"
wf1() { awk '/^val_weighted_f1:/ {print $2}' "$1/model.yaml"; }
echo "best: $run/best (epoch $(awk '/^epoch:/ {print $2}' "$run/best/model.yaml"), validation weighted F1 $(wf1 "$run/best"))"
if [[ "${INSTALL:-0}" == 1 ]]; then
  . experiments/install_checkpoint.sh
  install_checkpoint "$run/best" colour
fi
echo "total: $(( $(date +%s) - t0 )) s"
