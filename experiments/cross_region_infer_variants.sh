#!/usr/bin/env bash
# Inference settings selected on the cross-region mean (issue 13: "model selection (epoch, recipe,
# thresholds) uses the cross-region mean"): the trained fold models of experiments/cross_region.sh
# (FOLDS_FROM, default experiments/out/cross_region) segment their held-out units once per variant
# of the terraseg-infer options, and one table gives every unit's weighted F1 per variant, the mean,
# the worst unit and the ISPRS total ground errors (fold 1's model).
#   bash experiments/cross_region_infer_variants.sh > experiments/logs/cross_region_infer_variants.md
# Env: FOLDS_FROM (the OUT of a cross_region.sh run with trained folds), OUT (experiments/out/
#      cross_region_variants), BIN (build/bin), VARIANTS (names below; default all), EPOCHS / TILES
#      (the folds' budget, for the summary's label: 16 x 160).
set -euo pipefail
cd "$(dirname "$0")/.."
FOLDS_FROM=${FOLDS_FROM:-experiments/out/cross_region}
OUT=${OUT:-experiments/out/cross_region_variants}
BIN=${BIN:-build/bin}
declare -A SET=(
  [default]=""
  [density_off]="--set density.enabled=false"
  [density_max_4]="--set density.max_scale=4"
  [floating_slope_0.5]="--set post.ground_components.floating_slope=0.5"
  [floating_slope_1]="--set post.ground_components.floating_slope=1"
  [density_off+floating_slope_0.5]="--set density.enabled=false --set post.ground_components.floating_slope=0.5"
  [noise_off]="--set noise.enabled=false"
  [before_noise_and_floating]="--set noise.enabled=false --set post.ground_components.floating_p_max=0.95"
  [floating_off]="--set post.ground_components.floating=false"
  [floating_p_max_0.95]="--set post.ground_components.floating_p_max=0.95"
  [floating_p_max_0.8]="--set post.ground_components.floating_p_max=0.8"
  [floating_p_max_0.7]="--set post.ground_components.floating_p_max=0.7"
  [floating_p_max_0.6]="--set post.ground_components.floating_p_max=0.6"
  [floating_max_height_1]="--set post.ground_components.max_height=1"
  [noise_single]="--set noise.max_cluster=1"
  [noise_cluster_8]="--set noise.max_cluster=8"
  [tta_2]="--set tta=2"
  [tta_4]="--set tta=4"
  [tta_8]="--set tta=8"
  [tile_xy_128]="--set tile_xy=128"
  [sparse_vegetation_off]="--set post.sparse_vegetation.enabled=false"
  [floating_p_max_0.5]="--set post.ground_components.floating_p_max=0.5"
  [max_height_0.3]="--set post.ground_components.max_height=0.3"
  [reference_density_3]="--set density.reference_density=3"
)
VARIANTS=${VARIANTS:-"default density_off density_max_4 floating_slope_0.5"}
FROM=$(cd "$FOLDS_FROM" && pwd)
echo "# $(date -u +%FT%TZ) git $(git rev-parse --short HEAD)$(git diff --quiet HEAD -- infer data || echo '+changes'), fold models of $FOLDS_FROM, load: $(uptime | sed 's/.*load average: //')"
for v in $VARIANTS; do
  o="$OUT/$v"
  mkdir -p "$o"
  for k in 1 2 3 4; do
    [[ -f "$FROM/fold$k/run/last/model.yaml" ]] || { echo "cross_region_infer_variants: $FROM/fold$k is not trained" >&2; exit 1; }
    mkdir -p "$o/fold$k"
    ln -sfn "$FROM/fold$k/run" "$o/fold$k/run"
  done
  [[ -d "$FROM/rf" ]] && ln -sfn "$FROM/rf" "$o/rf"
  echo "variant $v: terraseg-infer ${SET[$v]:-(defaults)}" >&2
  BIN=$BIN SHIPPED=0 STEPS="infer summary" EPOCHS=${EPOCHS:-16} TILES=${TILES:-160} \
    INFER_SET="--set threads=1 ${SET[$v]}" bash experiments/cross_region.sh "$o" > "$o/run.log" 2>&1
done
args=()
for v in $VARIANTS; do args+=("$v=$OUT/$v"); done
python3 experiments/cross_region_compare.py "${args[@]}"
