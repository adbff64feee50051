#!/usr/bin/env bash
# Equal wall-clock budget on the 2-core machine: the 2.5D pillar U-Net (the
# default, experiments/pretrain.yaml) against the dense 3D U-Net
# (experiments/pretrain_unet3d.yaml), trained side by side with one torch
# thread each, on the same tile stores (experiments/pretrain.sh), with the same
# seed, learning rate and schedule; each is scored every epoch on the held-out
# Montpellier tile. The epoch counts of the two configs were set from a short
# timing run (pillar 3.47 tiles/s, dense 3D 0.32 tiles/s, side by side) so that
# both take about the same time (2026-12-12: 4101 s and 3173 s of training, the
# pillar run slowed by other jobs late on); the script reports the real times.
#   bash experiments/compare_arch.sh [OUT]     (default OUT = experiments/out/compare_arch)
# Env: BIN (build/bin), REAL (../shared/data/real).
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-experiments/out/compare_arch}
mkdir -p "$OUT/pillar2d" "$OUT/unet3d"
PREPARE_ONLY=1 bash experiments/pretrain.sh "$OUT/pillar2d"
for f in "$OUT"/pillar2d/*.h5 "$OUT"/pillar2d/*.h5.txt "$OUT"/pillar2d/synth_*.las; do
  ln -sf "$(realpath "$f")" "$OUT/unet3d/"
done
t0=$(date +%s)
CONFIG=experiments/pretrain.yaml bash experiments/pretrain.sh "$OUT/pillar2d" > "$OUT/pillar2d.log" 2>&1 &
p1=$!
CONFIG=experiments/pretrain_unet3d.yaml bash experiments/pretrain.sh "$OUT/unet3d" > "$OUT/unet3d.log" 2>&1 &
p2=$!
wait $p1 $p2
echo "both done after $(( $(date +%s) - t0 )) s"
for a in pillar2d unet3d; do
  awk -F, -v a=$a 'NR>1 {s+=$13; if ($6>b) {b=$6; e=$1; g=$7; bu=$8; t=$9}; last=$6; n=$1}
    END {printf "%s: best epoch %d of %d: val wF1 %.4f (F1 ground %.4f building %.4f tree %.4f); last epoch %.4f; training %.0f s\n",
         a, e, n, b, g, bu, t, last, s}' "$OUT/$a/run/log.csv"
done
