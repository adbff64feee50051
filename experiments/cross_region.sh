#!/usr/bin/env bash
# Cross-region evaluation (issue 13, Deliver 1): folds that hold out whole regions of
# ../shared/data/real. Each fold trains G/S from scratch on every region it does not hold out
# (terraseg-prepare stores, terraseg-train with the fold budget, last epoch: no selection on any
# tile), then segments every file of its held-out regions with terraseg-infer (default inference
# config) and scores them at point level with terraseg-eval (2 ground, 6 building, 3/4/5 tree;
# other codes ignored). ISPRS (ground vs object only) is scored by its total ground error.
#
#   bash experiments/cross_region.sh [OUT]          (default OUT = experiments/out/cross_region)
#
# Folds (held-out scoring units; a unit = one region, scored over all its files):
#   1: montpellier (6 tiles), isprs (samp11, samp12)
#   2: montpellier_dense (fr_bat, fr_centre = crop_1 + crop_2, fr_bridge), toronto (ttp_2015)
#   3: stbarth, delft (ground + building), rgb (sample_c, autzen_trim in feet, lidarprod)
#   4: sparse, regions (savoie, corsica, pyrenees, mississippi in US feet, warsaw)
#   all: holds out nothing but montpellier/77055_627760 (the tile of RESULTS.md's "## Inference"
#        figures) and the east (test) half of sparse/ (reproduce.sh's Table 1), for the shipped
#        model (experiments/train_default.sh); nothing scored
# Recipe (the same for every fold and for the shipped model; CONFIG + the stores below):
#   - every training unit of the fold, plus the synthetic scenes of SYNTH (terraseg-synth aircraft 10 pts/m^2
#     and uav 25 pts/m^2, never held out); units labelled ground-only (isprs, rgb_autzen: their
#     objects are class 1 = ignored) are scored but never trained on (TRAIN_EXCLUDE);
#   - stores at the checkpoint's 0.5 m grid: dense units 4 rotations, 40% of the copies thinned down
#     to 3% of the points; sparse units (< 1 pts/m^2: SPARSE_UNITS) 1 rotation; tiles with fewer than
#     128 core points left out (MIN_POINTS);
#   - coarse copies at COARSE voxel sizes (default 1.0 2.0 m; dense units 4 rotations, 80% of the
#     copies thinned down to 0.5%; sparse units 1 rotation): the checkpoint records voxel_scales [1, 2, 4], what infer's density adaptation
#     (infer/density_adapt.hpp) needs to voxelize sparse files coarser;
#   - CONFIG (experiments/recipe.yaml): the pillar2d G/S of pretrain.yaml, class-balanced loss
#     (inv_sqrt), colour-blind, return-aware (return features dropped on a fifth of the tiles);
#     experiments/recipe_return_blind.yaml is the return-blind recipe of the earlier runs;
#   - last epoch, no selection on any tile.
# Env:
#   EPOCHS, TILES   per-fold training budget: EPOCHS epochs of at most TILES random tiles
#                   (default 10 x 120; the shipped model: experiments/train_default.sh); the CPU
#                   seconds each fold used are measured and reported (summary, budget.tsv)
#   CONFIG          training config (default experiments/recipe.yaml)
#   COARSE          voxel sizes of the coarse copies ("" = none)
#   FOLDS           which folds (default "1 2 3 4")
#   STEPS           which steps (default "prepare train shipped rf summary"; rf only with RF=1);
#                   "infer": only segment and score the held-out units again with the trained fold
#                   models (their old predictions removed first), e.g. after an inference change
#   SHIPPED=1       also score models/default on the same held-out units (SHIPPED_TRAINED_ON:
#                   the units it was trained on; those rows are NOT held out for it and the
#                   summary marks them; default: the 2026-12-12 checkpoint's montpellier minus
#                   77055_627760, montpellier_dense and stbarth)
#   RF=1            also run the random-forest baseline (../shared/tools/baseline/rf_peer.py,
#                   python3-sklearn) on the same folds
#   TRAIN_SET       extra terraseg-train options of every fold (e.g. "--set seed=2": another training
#                   seed of the same recipe; use another OUT)
#   INFER_SET       extra terraseg-infer options (e.g. "--set threads=1" beside a training run)
#   SYNTH           the synthetic training scenes (default: synth_air synth_uav, the city scenes;
#                   synth_mtn_air synth_mtn_uav, mountain scenes on steep rough terrain, are
#                   prepared too: SYNTH="synth_air synth_uav synth_mtn_air synth_mtn_uav" trains
#                   with them, which scored lower on the cross-region mean:
#                   experiments/logs/cross_region_recipes.md)
#   BIN (build/bin), REAL (../shared/data/real), THREADS (1: torch threads of the training)
# Outputs: OUT/stores/*.h5, OUT/fold<k>/{run,pred,eval}/, OUT/fold<k>/train_stores.txt (the fold's
# --data list), OUT/shipped/, OUT/rf/, OUT/summary.md (per unit and fold: F1 per class where the
# class has >= 2000 truth points, weighted F1, then the mean and the worst unit per model),
# OUT/budget.tsv (CPU seconds per step).
# Interrupted? Run it again: finished stores, runs and predictions are kept.
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${BIN:-build/bin}
REAL=${REAL:-../shared/data/real}
OUT=${1:-experiments/out/cross_region}
EPOCHS=${EPOCHS:-10}
TILES=${TILES:-120}
CONFIG=${CONFIG:-experiments/recipe.yaml}
COARSE=${COARSE-"1.0 2.0"}
FOLDS=${FOLDS:-"1 2 3 4"}
STEPS=${STEPS:-"prepare train shipped rf summary"}
THREADS=${THREADS:-1}
INFER_SET=${INFER_SET:-}
TRAIN_SET=${TRAIN_SET:-}
SYNTH=${SYNTH:-"synth_air synth_uav"}
TRAIN_EXCLUDE="isprs rgb_autzen"
SPARSE_UNITS="sparse savoie pyrenees mississippi toronto"
MIN_POINTS=${MIN_POINTS:-128}
step() { [[ " $STEPS " == *" $1 "* ]]; }
mkdir -p "$OUT/stores"
BUDGET="$OUT/budget.tsv"
[[ -s "$BUDGET" ]] || printf 'step\tcpu_s\twall_s\n' > "$BUDGET"

source experiments/regions.sh   # UNIT: scoring unit -> files (the cwd is the repository root)
declare -A FOLD=(
  [1]="montpellier isprs"
  [2]="fr_bat fr_centre fr_bridge toronto"
  [3]="stbarth delft rgb_sample_c rgb_autzen rgb_lidarprod"
  [4]="sparse savoie corsica pyrenees mississippi warsaw"
  [all]=""
)
ALL_UNITS="montpellier isprs fr_bat fr_centre fr_bridge toronto stbarth delft rgb_sample_c rgb_autzen rgb_lidarprod sparse savoie corsica pyrenees mississippi warsaw"

# timed STEP cmd...: runs cmd, appends its CPU seconds (user+sys, children) and wall seconds.
timed() {
  local step=$1; shift
  local tf; tf=$(mktemp)
  /usr/bin/time -f '%U %S %e' -o "$tf" "$@"
  awk -v s="$step" '{printf "%s\t%.1f\t%.1f\n", s, $1 + $2, $3}' "$tf" >> "$BUDGET"
  rm -f "$tf"
}

# 1. Training stores per unit (shared by the folds that train on it) and of the synthetic scenes:
#    NAME.h5 at the checkpoint's 0.5 m grid, NAME_v<size>.h5 at each COARSE voxel size.
# prep_unit NAME DENSITY(dense|sparse) FILES...
prep_unit() {
  local name=$1 kind=$2; shift 2
  local fine="--set rotations=4 --set thin_probability=0.4 --set thin_keep_min=0.03"
  local coarse="--set rotations=4 --set thin_probability=0.8 --set thin_keep_min=0.005"
  if [[ $kind == sparse ]]; then fine="--set rotations=1"; coarse="--set rotations=1"; fi
  local st="$OUT/stores/$name.h5"
  # shellcheck disable=SC2086
  [[ -s "$st" ]] || timed "prepare $name" "$BIN/terraseg-prepare" "$@" --output "$st" --quiet $fine \
    --set min_core_points=$MIN_POINTS > "$st.txt"
  for v in $COARSE; do
    st="$OUT/stores/${name}_v$v.h5"
    # shellcheck disable=SC2086
    [[ -s "$st" ]] || timed "prepare $name v$v" "$BIN/terraseg-prepare" "$@" --output "$st" --quiet \
      $coarse --set voxel.voxel_size=$v --set min_core_points=$MIN_POINTS > "$st.txt"
  done
}
if step prepare; then
  for u in $ALL_UNITS montpellier5; do
    [[ " $TRAIN_EXCLUDE " == *" $u "* ]] && continue
    files=()
    for f in ${UNIT[$u]}; do files+=("$REAL/$f"); done
    kind=dense
    [[ " $SPARSE_UNITS " == *" $u "* ]] && kind=sparse
    prep_unit "$u" "$kind" "${files[@]}"
  done
  [[ -s "$OUT/stores/synth_air.las" ]] || "$BIN/terraseg-synth" --quiet --seed 101 --style aircraft --size-m 160 \
    -o "$OUT/stores/synth_air.las"
  [[ -s "$OUT/stores/synth_uav.las" ]] || "$BIN/terraseg-synth" --quiet --seed 102 --style uav --size-m 160 \
    --set density_uav=25 -o "$OUT/stores/synth_uav.las"
  # Mountain scenes (terrain_roughness: creased rock faces up to ~60 degrees, few buildings): ground
  # that is steep and rough, which no city scene has (regions/corsica, regions/pyrenees).
  [[ -s "$OUT/stores/synth_mtn_air.las" ]] || "$BIN/terraseg-synth" --quiet --seed 201 --style aircraft --size-m 200 \
    --set terrain_amplitude=35 --set terrain_roughness=8 --set park_fraction=0.3 --set street_tree_fraction=0.3 \
    -o "$OUT/stores/synth_mtn_air.las"
  [[ -s "$OUT/stores/synth_mtn_uav.las" ]] || "$BIN/terraseg-synth" --quiet --seed 202 --style uav --size-m 160 \
    --set density_uav=25 --set terrain_amplitude=20 --set terrain_roughness=10 --set park_fraction=0.3 \
    --set street_tree_fraction=0.3 -o "$OUT/stores/synth_mtn_uav.las"
  for s in $SYNTH; do prep_unit "$s" dense "$OUT/stores/$s.las"; done
  # The fine-tuning half of sparse/ (experiments/reproduce.sh's west half): what fold "all" trains on,
  # so that reproduce.sh's Table 1 (the shipped model on the east half) stays on data it never saw.
  [[ -s "$OUT/stores/sparse_west.las" ]] || "$BIN/terraseg-crop" -q --input "$REAL/${UNIT[sparse]}" \
    --output "$OUT/stores/sparse_west.las" --half west
  prep_unit sparse_west sparse "$OUT/stores/sparse_west.las"
fi

# infer_unit MODEL_DIR PRED_DIR EVAL_JSON UNIT: segments and scores one unit.
infer_unit() {
  local ck=$1 pd=$2 js=$3 u=$4 truth=() pred=()
  mkdir -p "$pd" "$(dirname "$js")"
  for f in ${UNIT[$u]}; do
    local p; p="$pd/$(basename "$f")"
    # shellcheck disable=SC2086
    [[ -s "$p" ]] || timed "infer $u $(basename "$f") ($ck)" "$BIN/terraseg-infer" -i "$REAL/$f" -o "$p" -c "$ck" \
      --quiet $INFER_SET
    truth+=(--truth "$REAL/$f"); pred+=(--pred "$p")
  done
  if [[ "$u" == isprs ]]; then
    for f in ${UNIT[$u]}; do
      "$BIN/terraseg-eval" --quiet --truth "$REAL/$f" --pred "$pd/$(basename "$f")" --ground-errors \
        --json "${js%.json}_$(basename "$f" .las).json" > "${js%.json}_$(basename "$f" .las).txt"
    done
  else
    "$BIN/terraseg-eval" --quiet "${truth[@]}" "${pred[@]}" --json "$js" > "${js%.json}.txt"
  fi
}

# 2. Folds: every training store of the units the fold does not hold out (the 0.5 m stores
#    first: the checkpoint's grid is the first store's), then the fold's held-out units scored.
for k in $FOLDS; do
  fd="$OUT/fold$k"
  mkdir -p "$fd"
  fine=() coarse=()
  units="$ALL_UNITS"
  if [[ $k == all ]]; then units="montpellier5 ${ALL_UNITS#montpellier }"; units=${units/ sparse / sparse_west }; fi
  for u in $units $SYNTH; do
    [[ " ${FOLD[$k]} $TRAIN_EXCLUDE " == *" $u "* ]] && continue
    for st in "$OUT/stores/$u.h5" $(for v in $COARSE; do echo "$OUT/stores/${u}_v$v.h5"; done); do
      grep -qx "tiles 0" "$st.txt" && continue  # e.g. mississippi: no tile has MIN_POINTS core points
      if [[ $st == *_v*.h5 ]]; then coarse+=(--data "$st"); else fine+=(--data "$st"); fi
    done
  done
  echo "${fine[*]} ${coarse[*]}" > "$fd/train_stores.txt"  # the fold's --data list (experiments/mesh_colour.sh)
  if step train && [[ ! -f "$fd/run/last/model.yaml" ]]; then
    resume=()
    [[ -f "$fd/run/last/trainer_state.yaml" ]] && resume=(--resume)
    echo "fold $k: training without ${FOLD[$k]:-nothing} ($(( (${#fine[@]} + ${#coarse[@]}) / 2 )) stores), budget $EPOCHS epochs x $TILES tiles" >&2
    # shellcheck disable=SC2086
    timed "train fold$k ($EPOCHS x $TILES)" "$BIN/terraseg-train" "${fine[@]}" "${coarse[@]}" --output "$fd/run" \
      --config "$CONFIG" --set "epochs=$EPOCHS" --set "max_tiles_per_epoch=$TILES" --set "threads=$THREADS" --quiet \
      $TRAIN_SET "${resume[@]}"
  fi
  if step infer; then
    [[ -f "$fd/run/last/model.yaml" ]] || { echo "cross_region: fold $k is not trained ($fd/run/last)" >&2; exit 1; }
    rm -rf "$fd/pred" "$fd/eval"
  fi
  if step train || step infer; then
    for u in ${FOLD[$k]}; do infer_unit "$fd/run/last" "$fd/pred/$u" "$fd/eval/$u.json" "$u"; done
  fi
done

# 3. The shipped model on the same units.
#    Its predictions are kept only while models/default is the model that made them.
if [[ "${SHIPPED:-1}" == 1 ]] && step shipped; then
  mkdir -p "$OUT/shipped"
  if ! cmp -s models/default/model.yaml "$OUT/shipped/model.yaml"; then
    rm -rf "$OUT/shipped/pred" "$OUT/shipped/eval"
    cp models/default/model.yaml "$OUT/shipped/model.yaml"
  fi
  echo "${SHIPPED_TRAINED_ON:-montpellier fr_bat fr_centre fr_bridge stbarth}" > "$OUT/shipped/trained_on.txt"
  for k in $FOLDS; do
    for u in ${FOLD[$k]}; do infer_unit models/default "$OUT/shipped/pred/$u" "$OUT/shipped/eval/$u.json" "$u"; done
  done
fi

# 4. The random-forest baseline on the same folds (its own scorer prints per file; we score its
#    predictions with terraseg-eval like the others).
if [[ "${RF:-0}" == 1 ]] && step rf; then
  RFPY=${RFPY:-../shared/tools/baseline/rf_peer.py}
  for k in $FOLDS; do
    rd="$OUT/rf/fold$k"
    mkdir -p "$rd"
    train=() test=()
    for u in $ALL_UNITS; do
      for f in ${UNIT[$u]}; do
        if [[ " ${FOLD[$k]} " == *" $u "* ]]; then test+=("$REAL/$f"); else train+=("$REAL/$f"); fi
      done
    done
    [[ -f "$rd/done" ]] || { timed "rf fold$k" nice -n 10 /usr/bin/python3 "$RFPY" --train "${train[@]}" --test "${test[@]}" \
      --out "$rd" > "$rd/rf.txt" && touch "$rd/done"; }
    for u in ${FOLD[$k]}; do
      truth=() pred=()
      for f in ${UNIT[$u]}; do truth+=(--truth "$REAL/$f"); pred+=(--pred "$rd/$(basename "$f" .las).pred.las"); done
      mkdir -p "$OUT/rf/eval"
      if [[ "$u" == isprs ]]; then
        for f in ${UNIT[$u]}; do
          "$BIN/terraseg-eval" --quiet --truth "$REAL/$f" --pred "$rd/$(basename "$f" .las).pred.las" --ground-errors \
            > "$OUT/rf/eval/isprs_$(basename "$f" .las).txt"
        done
      else
        "$BIN/terraseg-eval" --quiet "${truth[@]}" "${pred[@]}" --json "$OUT/rf/eval/$u.json" > "$OUT/rf/eval/$u.txt"
      fi
    done
  done
fi

# 5. Summary (of the folds that hold out something).
if step summary; then
  for k in $FOLDS; do
    if [[ -n "${FOLD[$k]}" ]]; then printf '%s\t%s\n' "$k" "${FOLD[$k]}"; fi
  done > "$OUT/folds.tsv"
  python3 experiments/cross_region_summary.py "$OUT" "$EPOCHS x $TILES" > "$OUT/summary.md"
  cat "$OUT/summary.md"
fi
