#!/usr/bin/env bash
# How the floating-ground settings of post.ground_components were chosen:
# weighted F1 of terraseg-infer + terraseg-eval on two Montpellier TRAINING
# tiles (not the held-out 77055_627760) for several height thresholds
# (max_height, with every ground point allowed to float), then for several
# confidence gates (floating_p_max: only ground points with P(ground) below it
# may float) at the default max_height. Then the same sweeps on the held-out
# tile, for information only (it did not pick the defaults), and on
# rgb/lidarprod (rough terrain, unseen real data).
#   bash experiments/infer_tune_floating.sh
# Env: BIN (build/bin), CKPT (models/default), REAL (../shared/data/real), OUT.
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${BIN:-build/bin}
CKPT=${CKPT:-models/default}
REAL=${REAL:-../shared/data/real}
OUT=${OUT:-experiments/out/infer}
mkdir -p "$OUT"
for tile in 77050_627755 77060_627760 77055_627760 lidarprod; do
  f="$REAL/montpellier/$tile.las"
  [[ $tile == lidarprod ]] && f="$REAL/rgb/lidarprod_870000_6618000.las"
  [[ $tile == 77055_627760 ]] && echo "-- held-out tile (information only):"
  [[ $tile == lidarprod ]] && echo "-- rgb/lidarprod, unseen real data (information only; vegetation unscored):"
  run() {  # label, --set options...
    local label=$1; shift
    "$BIN/terraseg-infer" --input "$f" --output "$OUT/tune.las" --checkpoint "$CKPT" --quiet "$@"
    line=$("$BIN/terraseg-eval" --truth "$f" --pred "$OUT/tune.las" --quiet | sed '/^$/q' |
      grep -E '^\| (ground|building|tree|weighted avg) ' | awk -F'|' '{printf "%s F1 %s;", $2, $5}' | tr -s ' ')
    echo "$tile $label: $line"
  }
  for mh in 2.0 1.0 0.5 0.3 0.2; do
    run "max_height=$mh floating_p_max=1" --set post.ground_components.max_height=$mh \
      --set post.ground_components.floating_p_max=1
  done
  for gate in 0.99 0.95 0.9 0.8; do
    run "max_height=0.5 floating_p_max=$gate" --set post.ground_components.max_height=0.5 \
      --set post.ground_components.floating_p_max=$gate
  done
done
rm -f "$OUT/tune.las"
