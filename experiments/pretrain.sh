#!/usr/bin/env bash
# Pre-trains the default G/S checkpoint (models/default) on the shared dense real data
#   montpellier/ minus the held-out validation tile 77055_627760, montpellier_dense/, stbarth/
# plus two synthetic scenes (terraseg-synth: one aircraft style at 10 pts/m^2, one uav style at
# 25 pts/m^2; the model is colour-blind, see blind_features in the config), via terraseg-prepare
# (rotation + thinning augmentation) then terraseg-train, validating every epoch on the held-out
# Montpellier tile (never trained on). terraseg-train keeps the best epoch by validation weighted F1
# (OUT/run/best) and the last one (OUT/run/last); the last one is what INSTALL=1 ships.
#
#   bash experiments/pretrain.sh [OUT]     (default OUT = experiments/out/pretrain)
# Env: BIN (default build/bin), REAL (default ../shared/data/real),
#      CONFIG (default experiments/pretrain.yaml; experiments/pretrain_unet3d.yaml = the dense 3D
#      baseline of experiments/compare_arch.sh), EPOCHS (override), THREADS (default 1: with two
#      runs side by side on the 2-core machine, one torch thread each),
#      SYNTH=0 to train on the real data only (no synthetic scenes),
#      PREPARE_ONLY=1 to stop after the tile stores, INSTALL=1 to copy the last epoch (SHIP=best: the
#      best epoch on the validation tile) to models/default.
# Interrupted? Run it again: finished tile stores are kept and training --resumes.
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${BIN:-build/bin}
REAL=${REAL:-../shared/data/real}
OUT=${1:-experiments/out/pretrain}
THREADS=${THREADS:-1}
VAL_TILE=77055_627760
mkdir -p "$OUT"
start=$(date +%s)

# 1. Tile stores. Each place is its own scene (its own tiling and DTM).
#    Real training copies: 4 rotations (0/90/180/270 deg about the scene centre: the
#    grid is re-voxelized, so these are not just index permutations) and
#    point-level thinning of 40% of the copies down to 3% of the points
#    (density augmentation with features recomputed). Synthetic scenes: 1 rotation
#    (they are larger; 72 of 389 tiles).
AUG=(--set thin_probability=0.4 --set thin_keep_min=0.03)
train_mtp=()
for f in "$REAL"/montpellier/*.las; do
  [[ "$(basename "$f" .las)" == "$VAL_TILE" ]] || train_mtp+=("$f")
done
# prep OUT.h5 "options..." inputs...  (inputs first: --set takes several values)
prep() {
  local out=$1 opts=$2; shift 2
  [[ -s "$out" ]] || "$BIN/terraseg-prepare" "$@" --output "$out" --quiet $opts > "$out.txt"
}
prep "$OUT/train_montpellier.h5" "--set rotations=4 ${AUG[*]}" "${train_mtp[@]}"
for f in "$REAL"/montpellier_dense/*.las; do
  prep "$OUT/train_dense_$(basename "$f" .las).h5" "--set rotations=4 ${AUG[*]}" "$f"
done
prep "$OUT/train_stbarth.h5" "--set rotations=4 ${AUG[*]}" "$REAL/stbarth/stbarth_100m.las"
if [[ "${SYNTH:-1}" != 0 ]]; then
  [[ -s "$OUT/synth_air.las" ]] || "$BIN/terraseg-synth" --quiet --seed 101 --style aircraft --size-m 160 -o "$OUT/synth_air.las"
  [[ -s "$OUT/synth_uav.las" ]] || "$BIN/terraseg-synth" --quiet --seed 102 --style uav --size-m 160 \
    --set density_uav=25 -o "$OUT/synth_uav.las"
  prep "$OUT/train_synth_air.h5" "--set rotations=1 ${AUG[*]}" "$OUT/synth_air.las"
  prep "$OUT/train_synth_uav.h5" "--set rotations=1 ${AUG[*]} --set seed=2" "$OUT/synth_uav.las"
fi
prep "$OUT/val_montpellier_$VAL_TILE.h5" "--set rotations=1" "$REAL/montpellier/$VAL_TILE.las"
echo "prepare: $(( $(date +%s) - start )) s"
[[ "${PREPARE_ONLY:-0}" == 1 ]] && exit 0

# 2. Training (every option not in CONFIG: configs/train.yaml defaults).
data=()
for f in "$OUT"/train_*.h5; do data+=(--data "$f"); done
extra=()
[[ -n "${EPOCHS:-}" ]] && extra+=(--set "epochs=$EPOCHS")
resume=()
[[ -f "$OUT/run/last/trainer_state.yaml" ]] && resume=(--resume)
t0=$(date +%s)
"$BIN/terraseg-train" "${data[@]}" --val "$OUT/val_montpellier_$VAL_TILE.h5" --output "$OUT/run" \
  --config "${CONFIG:-experiments/pretrain.yaml}" --set "threads=$THREADS" "${extra[@]}" "${resume[@]}"
echo "train: $(( $(date +%s) - t0 )) s"
wf1() { awk '/^val_weighted_f1:/ {print $2}' "$1/model.yaml"; }
echo "best epoch: $OUT/run/best (validation weighted F1 $(wf1 "$OUT/run/best"))"
echo "last epoch: $OUT/run/last (validation weighted F1 $(wf1 "$OUT/run/last"))"
echo "log: $OUT/run/log.csv  curves: $OUT/run/curves.png"
# What ships is the LAST epoch (the end of the cosine schedule), not the epoch that scored best on the
# validation tile: no selection on any tile, and in the 2026-12-12 run the best-on-validation epoch
# (25 of 48) generalised badly to 0.3 pts/m^2 (experiments/RESULTS.md, ## Pre-training). SHIP=best
# installs the best epoch instead.
if [[ "${INSTALL:-0}" == 1 ]]; then
  . experiments/install_checkpoint.sh
  install_checkpoint "$OUT/run/${SHIP:-last}" default
fi
