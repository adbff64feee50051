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
# Env:
#   EPOCHS, TILES   per-fold training budget: EPOCHS epochs of at most TILES random tiles
#                   (default 4 x 60; the shipped model had 48 x 180); the CPU seconds each fold
#                   used are measured and reported (train_cpu_s in the summary)
#   CONFIG          training config (default experiments/pretrain.yaml, the shipped recipe)
#   PREP            extra terraseg-prepare options of every training store
#                   (default: 2 rotations, 40% of the copies thinned down to 3% of the points)
#   FOLDS           which folds (default "1 2 3 4")
#   SHIPPED=1       also score models/default on the same held-out units (it was trained on
#                   montpellier minus 77055_627760, montpellier_dense and stbarth: those rows
#                   are NOT held out for it, the summary marks them)
#   RF=1            also run the random-forest baseline (../shared/tools/baseline/rf_peer.py,
#                   python3-sklearn) on the same folds
#   BIN (build/bin), REAL (../shared/data/real), THREADS (1: torch threads of the training)
# Outputs: OUT/stores/*.h5, OUT/fold<k>/{run,pred,eval}/, OUT/shipped/, OUT/rf/, OUT/summary.md
# (per unit and fold: F1 per class where the class has >= 2000 truth points, weighted F1, then the
# mean and the worst unit per model), OUT/budget.tsv (CPU seconds per step).
# Interrupted? Run it again: finished stores, runs and predictions are kept.
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${BIN:-build/bin}
REAL=${REAL:-../shared/data/real}
OUT=${1:-experiments/out/cross_region}
EPOCHS=${EPOCHS:-4}
TILES=${TILES:-60}
CONFIG=${CONFIG:-experiments/pretrain.yaml}
PREP=${PREP:-"--set rotations=2 --set thin_probability=0.4 --set thin_keep_min=0.03"}
FOLDS=${FOLDS:-"1 2 3 4"}
THREADS=${THREADS:-1}
mkdir -p "$OUT/stores"
BUDGET="$OUT/budget.tsv"
[[ -s "$BUDGET" ]] || printf 'step\tcpu_s\twall_s\n' > "$BUDGET"

# Scoring units and their files (relative to REAL).
declare -A UNIT=(
  [montpellier]="montpellier/77050_627755.las montpellier/77050_627760.las montpellier/77055_627755.las montpellier/77055_627760.las montpellier/77060_627755.las montpellier/77060_627760.las"
  [isprs]="isprs/samp11.las isprs/samp12.las"
  [fr_bat]="montpellier_dense/mnx_bat.las"
  [fr_centre]="montpellier_dense/mnx_crop_1.las montpellier_dense/mnx_crop_2.las"
  [fr_bridge]="montpellier_dense/mnx_bridge.las"
  [toronto]="toronto/ttp_2015.las"
  [stbarth]="stbarth/stbarth_100m.las"
  [delft]="delft/ahn3_delft_2.las"
  [rgb_sample_c]="rgb/sample_c.las"
  [rgb_autzen]="rgb/autzen_trim.las"
  [rgb_lidarprod]="rgb/lidarprod_870000_6618000.las"
  [sparse]="sparse/semis_2021_0382_6565.las"
  [savoie]="regions/savoie_semis_2022_0906_6665.las"
  [corsica]="regions/corsica_1216477_6051706.las"
  [pyrenees]="regions/pyrenees_698000_6259242.las"
  [mississippi]="regions/mississippi_mvk_thin_usft.las"
  [warsaw]="regions/warsaw_small.las"
)
declare -A FOLD=(
  [1]="montpellier isprs"
  [2]="fr_bat fr_centre fr_bridge toronto"
  [3]="stbarth delft rgb_sample_c rgb_autzen rgb_lidarprod"
  [4]="sparse savoie corsica pyrenees mississippi warsaw"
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

# 1. One tile store per unit (shared by the folds that train on it).
for u in $ALL_UNITS; do
  st="$OUT/stores/$u.h5"
  [[ -s "$st" ]] && continue
  files=()
  for f in ${UNIT[$u]}; do files+=("$REAL/$f"); done
  # shellcheck disable=SC2086
  timed "prepare $u" "$BIN/terraseg-prepare" "${files[@]}" --output "$st" --quiet $PREP > "$st.txt"
done

# infer_unit MODEL_DIR PRED_DIR EVAL_JSON UNIT: segments and scores one unit.
infer_unit() {
  local ck=$1 pd=$2 js=$3 u=$4 truth=() pred=()
  mkdir -p "$pd" "$(dirname "$js")"
  for f in ${UNIT[$u]}; do
    local p; p="$pd/$(basename "$f")"
    [[ -s "$p" ]] || timed "infer $u $(basename "$f") ($ck)" "$BIN/terraseg-infer" -i "$REAL/$f" -o "$p" -c "$ck" --quiet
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

# 2. Folds.
for k in $FOLDS; do
  fd="$OUT/fold$k"
  mkdir -p "$fd"
  data=()
  for u in $ALL_UNITS; do
    [[ " ${FOLD[$k]} " == *" $u "* ]] || data+=(--data "$OUT/stores/$u.h5")
  done
  if [[ ! -f "$fd/run/last/model.yaml" ]]; then
    resume=()
    [[ -f "$fd/run/last/trainer_state.yaml" ]] && resume=(--resume)
    echo "fold $k: training without ${FOLD[$k]} (${#data[@]} args), budget $EPOCHS epochs x $TILES tiles" >&2
    timed "train fold$k ($EPOCHS x $TILES)" "$BIN/terraseg-train" "${data[@]}" --output "$fd/run" --config "$CONFIG" \
      --set "epochs=$EPOCHS" --set "max_tiles_per_epoch=$TILES" --set "threads=$THREADS" --quiet "${resume[@]}"
  fi
  for u in ${FOLD[$k]}; do infer_unit "$fd/run/last" "$fd/pred/$u" "$fd/eval/$u.json" "$u"; done
done

# 3. The shipped model on the same units.
if [[ "${SHIPPED:-1}" == 1 ]]; then
  for k in $FOLDS; do
    for u in ${FOLD[$k]}; do infer_unit models/default "$OUT/shipped/pred/$u" "$OUT/shipped/eval/$u.json" "$u"; done
  done
fi

# 4. The random-forest baseline on the same folds (its own scorer prints per file; we score its
#    predictions with terraseg-eval like the others).
if [[ "${RF:-0}" == 1 ]]; then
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

# 5. Summary.
for k in $FOLDS; do printf '%s\t%s\n' "$k" "${FOLD[$k]}"; done > "$OUT/folds.tsv"
python3 experiments/cross_region_summary.py "$OUT" "$EPOCHS x $TILES" > "$OUT/summary.md"
cat "$OUT/summary.md"
