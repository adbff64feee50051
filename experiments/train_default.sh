#!/usr/bin/env bash
# Trains the shipped G/S checkpoint (models/default) with the cross-region recipe on ALL the shared
# regions: experiments/cross_region.sh's fold "all" (holds out nothing; same stores, same
# experiments/recipe.yaml, the same code path as every evaluated fold), with a larger budget, and
# installs its last epoch (no selection on any tile) when INSTALL=1.
#
#   bash experiments/train_default.sh [OUT]     (default OUT = experiments/out/cross_region: the
#                                               stores are shared with the cross-region folds)
# Env: EPOCHS (default 48), TILES (default 240: the shipped model's budget), INSTALL=1 to copy OUT/foldall/run/last to
#      models/default; BIN, REAL, THREADS, COARSE as in cross_region.sh.
# CPU seconds of the training: OUT/budget.tsv ("train foldall").
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-experiments/out/cross_region}
EPOCHS=${EPOCHS:-48} TILES=${TILES:-240} FOLDS=all STEPS="prepare train" \
  bash experiments/cross_region.sh "$OUT"
if [[ "${INSTALL:-0}" == 1 ]]; then
  . experiments/install_checkpoint.sh
  install_checkpoint "$OUT/foldall/run/last" default
fi
