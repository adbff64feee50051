#!/usr/bin/env bash
# experiments/reproduce.sh [--quick] [options]
#
# Reproduces the published study on the shared real data with the project's
# binaries, and writes the tables into experiments/RESULTS.md
# (section "## Reproducing the published study"). Everything else goes under
# experiments/out/reproduce (or experiments/out/reproduce-quick).
#
#   0. split     sparse/semis_2021_0382_6565.las cut in two halves by x at the
#                median (terraseg-crop): west = fine-tuning half, east = test half
#   1. table1    the model pre-trained on dense data (montpellier*, stbarth; the
#                model engineer's checkpoint) applied to the test half as it is
#   2. table2    the rule-based annotation (terraseg-annotate) of the fine-tuning
#                half scored against its truth: published thresholds, and the
#                thresholds scaled with the measured density
#   3. table3    fine-tuning on the fine-tuning half (labels from the density-
#                scaled annotation: the published workflow), stage G frozen as
#                published and unfrozen as a variant (+ truth labels in the full
#                run); tested on the test half
#   4. fusion    the Montpellier and Toronto fusion benchmarks
#                (terraseg-bench-fusion run) with PNG pictures of the pair at each
#                step and seam-gap heat maps (terraseg-bench-repro-pictures)
#   5. results   tables + command + digests + wall times -> RESULTS.md
#
# Options:
#   --quick            fewer epochs / tiles (under 10 minutes on 2 cores); says so
#                      everywhere; writes experiments/out/reproduce-quick and does
#                      NOT touch RESULTS.md unless --write-results is given
#   --only PARTS       comma list of split,table1,table2,table3,fusion,results
#   --checkpoint DIR   pre-trained checkpoint (default: $TERRASEG_PRETRAINED, else
#                      models/dense_pretrained, else models/default, else
#                      experiments/out/pretrain/run/best)
#   --pretrain         run experiments/pretrain.sh first (the model engineer's
#                      script; slow) and use its checkpoint
#   --out DIR          output folder
#   --write-results / --no-write-results
#   --threads N        threads for the binaries (default: all cores)
# Environment: TERRASEG_BIN (binaries, default build/bin),
#              TERRASEG_REAL_DATA (default ../shared/data/real).
# Exit status: 0 when every requested part succeeded; 1 when a part failed
# (its section in RESULTS.md then says what is missing; no figure is made up).
set -uo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
BIN="${TERRASEG_BIN:-$ROOT/build/bin}"
DATA="${TERRASEG_REAL_DATA:-$ROOT/../shared/data/real}"
MODE=full
OUT=""
ONLY="split,table1,table2,table3,fusion,results"
CKPT="${TERRASEG_PRETRAINED:-}"
PRETRAIN=0
WRITE_RESULTS=""
THREADS=0
ARGS_ORIG="$*"
while [ $# -gt 0 ]; do
  case "$1" in
    --quick) MODE=quick ;;
    --only) ONLY="$2"; shift ;;
    --checkpoint) CKPT="$2"; shift ;;
    --pretrain) PRETRAIN=1 ;;
    --out) OUT="$2"; shift ;;
    --write-results) WRITE_RESULTS=1 ;;
    --no-write-results) WRITE_RESULTS=0 ;;
    --threads) THREADS="$2"; shift ;;
    -h|--help) sed -n '2,45p' "$0"; exit 0 ;;
    *) echo "reproduce.sh: unknown option '$1' (see --help)" >&2; exit 2 ;;
  esac
  shift
done
if [ -z "$OUT" ]; then
  if [ "$MODE" = quick ]; then OUT="$ROOT/experiments/out/reproduce-quick"; else OUT="$ROOT/experiments/out/reproduce"; fi
fi
if [ -z "$WRITE_RESULTS" ]; then
  if [ "$MODE" = full ]; then WRITE_RESULTS=1; else WRITE_RESULTS=0; fi
fi
mkdir -p "$OUT"/{logs,status,data,table1,table2,table3,fusion}
OUT="$(cd "$OUT" && pwd)"
export OMP_NUM_THREADS="${OMP_NUM_THREADS:-$( [ "$THREADS" -gt 0 ] && echo "$THREADS" || nproc )}"

# ---------------------------------------------------------------- settings
SEED=1
SPARSE="$DATA/sparse/semis_2021_0382_6565.las"
FT="$OUT/data/finetune_west.las"   # fine-tuning half (truth labels)
TEST="$OUT/data/test_east.las"     # test half (truth labels)
# Fine-tuning budget. Quick: few epochs on few tiles, no validation split
# (best checkpoint = lowest training loss), no rotation copies.
if [ "$MODE" = quick ]; then
  FT_EPOCHS=2; FT_MAX_TILES=16; FT_ROTATIONS=1; TRUTH_VARIANT=0; FT_VAL=0; POST_VARIANT=0
else
  FT_EPOCHS=6; FT_MAX_TILES=120; FT_ROTATIONS=6; TRUTH_VARIANT=1; FT_VAL=1; POST_VARIANT=1
fi
POST_VARIANT="${REPRO_POST_VARIANT:-$POST_VARIANT}"
FT_VAL_SPLIT=p80
FT_EPOCHS="${REPRO_FT_EPOCHS:-$FT_EPOCHS}"
FT_MAX_TILES="${REPRO_FT_MAX_TILES:-$FT_MAX_TILES}"
TRUTH_VARIANT="${REPRO_TRUTH_VARIANT:-$TRUTH_VARIANT}"
# libgomp's spinning threads cost more than they gain on a shared machine.
export OMP_WAIT_POLICY="${OMP_WAIT_POLICY:-passive}"
# Annotation on 0.3 pts/m2: the density step's threshold (60 neighbours in
# 3 m) and the component size (100 points) scaled by measured density / the
# reference density, the option issue 3 asks for (the published Boston data
# needed 20 instead of 60); nothing tuned against truth.
ANNOT_DENSITY=(--set density.scale_with_density=true --set components.scale_with_density=true)
# Reference only (Table 2, variant d): the "sparse" profile of
# experiments/annotate_real.sh, whose thresholds were tuned against the truth
# of the whole sparse file (test half included), so it does not feed Table 3.
ANNOT_TUNED=(--set shape.features.knn=6 --set shape.max_roughness=0.1 --set components.distance=2
             --set density.scale_with_density=true --set components.scale_with_density=true)

# ---------------------------------------------------------------- helpers
say() { echo "reproduce[$MODE]: $*" >&2; }
now() { date +%s.%N; }
elapsed() { awk -v a="$1" -v b="$(now)" 'BEGIN{printf "%.1f", b-a}'; }
want() { case ",$ONLY," in *",$1,"*) return 0 ;; *) return 1 ;; esac; }
set_status() { echo "$2" > "$OUT/status/$1"; }
# run LOGNAME CMD...: logs to logs/LOGNAME.log, records the wall time.
run() {
  local name="$1"; shift
  local t0; t0=$(now)
  echo "+ $*" > "$OUT/logs/$name.log"
  "$@" >> "$OUT/logs/$name.log" 2>&1
  local rc=$?
  local dt; dt=$(elapsed "$t0")
  printf '%s\t%s\t%s\n' "$name" "$dt" "$rc" >> "$OUT/timings.tsv"
  if [ $rc -ne 0 ]; then
    say "FAILED: $name (exit $rc): $(grep -v '^+ ' "$OUT/logs/$name.log" | tail -n 1)"
  fi
  return $rc
}
need_bin() {
  local b
  for b in "$@"; do
    if [ ! -x "$BIN/$b" ]; then
      echo "missing binary $BIN/$b (build it: scripts/build.sh, or set TERRASEG_BIN)"
      return 1
    fi
  done
  return 0
}
# Markdown table of terraseg-eval's stdout (the first table only).
first_table() { awk 'BEGIN{t=0} /^\|/{print; t=1; next} t==1{exit}' "$1"; }
# sha256 of a file, or of every file of a folder (sorted, names relative).
digest() {
  if [ -d "$1" ]; then
    (cd "$1" && find . -type f ! -name '*.tmp-*' | LC_ALL=C sort | xargs sha256sum | sha256sum | cut -c1-64)
  else
    sha256sum "$1" | cut -c1-64
  fi
}
part_fail() { set_status "$1" "FAILED: $2"; say "part $1 FAILED: $2"; FAILED=1; }

T_START=$(now)
: > "$OUT/timings.tsv"
FAILED=0
{
  echo "mode=$MODE"
  echo "command=experiments/reproduce.sh $ARGS_ORIG"
  echo "date_utc=$(date -u +%Y-%m-%dT%H:%M:%SZ)"
  echo "git_revision=$(git -C "$ROOT" rev-parse --short HEAD 2>/dev/null || echo unknown)"
  echo "nproc=$(nproc)"
  echo "omp_threads=$OMP_NUM_THREADS"
  echo "cpu=$(grep -m1 'model name' /proc/cpuinfo 2>/dev/null | cut -d: -f2- | sed 's/^ *//')"
  echo "seed=$SEED"
  echo "bin=${BIN#$ROOT/}"
  echo "ft_epochs=$FT_EPOCHS"
  echo "ft_max_tiles=$FT_MAX_TILES"
  echo "ft_rotations=$FT_ROTATIONS"
  echo "ft_val=$FT_VAL"
  echo "truth_variant=$TRUTH_VARIANT"
  echo "post_variant=$POST_VARIANT"
} > "$OUT/run.env"
if [ "$MODE" = quick ]; then
  say "QUICK MODE: fine-tuning runs $FT_EPOCHS epochs on at most $FT_MAX_TILES tiles per epoch without rotation copies,"
  say "QUICK MODE: no truth-label variant, no ground-components-off inference variant; figures are NOT the full reproduction (run without --quick for those)"
fi
[ -f "$SPARSE" ] || { say "real data not found: $SPARSE (set TERRASEG_REAL_DATA)"; exit 1; }

# ---------------------------------------------------------------- 0. split
if want split || want table1 || want table2 || want table3; then
  if need_bin terraseg-crop > "$OUT/status/split" \
     && run split_west "$BIN/terraseg-crop" -q --input "$SPARSE" --output "$FT" --half west --report "$OUT/data/west.json" \
     && run split_east "$BIN/terraseg-crop" -q --input "$SPARSE" --output "$TEST" --half east --report "$OUT/data/east.json"; then
    set_status split ok
  else
    part_fail split "$(cat "$OUT/status/split" 2>/dev/null) could not split $SPARSE (see logs/split_*.log)"
  fi
fi
split_ok() { [ "$(cat "$OUT/status/split" 2>/dev/null)" = ok ]; }

# ---------------------------------------------------------------- checkpoint
resolve_checkpoint() {
  if [ "$PRETRAIN" = 1 ]; then
    if [ ! -x "$ROOT/experiments/pretrain.sh" ]; then
      echo "experiments/pretrain.sh (the model engineer's pre-training script) does not exist"; return 1
    fi
    run pretrain env BIN="$BIN" THREADS="$OMP_NUM_THREADS" bash "$ROOT/experiments/pretrain.sh" "$ROOT/experiments/out/pretrain" \
      || { echo "experiments/pretrain.sh failed (logs/pretrain.log)"; return 1; }
    CKPT="$ROOT/experiments/out/pretrain/run/best"
  fi
  if [ -z "$CKPT" ]; then
    # The study's dense pre-trained checkpoint (models/dense_pretrained: the
    # 2026-12-12 default, experiments/pretrain.sh; models/default has seen the
    # sparse fine-tuning half since 2026-12-18), then the shipped default, then
    # a local pre-training run.
    for c in "$ROOT/models/dense_pretrained" "$ROOT/models/default" "$ROOT/experiments/out/pretrain/run/best"; do
      if [ -f "$c/model.yaml" ]; then CKPT="$c"; break; fi
    done
  fi
  if [ -z "$CKPT" ] || [ ! -f "$CKPT/model.yaml" ]; then
    echo "no pre-trained checkpoint: none of models/dense_pretrained, models/default, experiments/out/pretrain/run/best holds a model.yaml (run experiments/pretrain.sh, or pass --checkpoint DIR)"
    return 1
  fi
  # Table 1 is only meaningful for a model that never saw the sparse data.
  if grep -qi 'semis_2021\|sparse' "$CKPT/model.yaml"; then
    echo "checkpoint $CKPT mentions the sparse data in its model.yaml (trained on it?): not a valid pre-trained model for Table 1"
    return 1
  fi
  CKPT="$(cd "$CKPT" && pwd)"
  return 0
}
CKPT_OK=0
if want table1 || want table3; then
  # (not in a subshell: resolve_checkpoint sets CKPT)
  if resolve_checkpoint > "$OUT/checkpoint.error"; then
    rm -f "$OUT/checkpoint.error"
    CKPT_OK=1
    echo "$CKPT" > "$OUT/checkpoint.path"
    digest "$CKPT" > "$OUT/checkpoint.sha256"
    grep -E '^(command|data_digest|git_revision|created_utc|epoch|val_weighted_f1|stages_trained)' "$CKPT/model.yaml" \
      > "$OUT/checkpoint.meta" 2>/dev/null || true
    say "pre-trained checkpoint: $CKPT (sha256 $(cat "$OUT/checkpoint.sha256" | cut -c1-16)...)"
  else
    say "$(cat "$OUT/checkpoint.error")"
  fi
fi

# infer_eval TAG CKPT_DIR INPUT_TRUTH OUTDIR: terraseg-infer + terraseg-eval,
# with the shipped inference config; then (POST_VARIANT=1) again with the
# ground-components post-processing step off (OUTDIR/nogcc/): that step's
# defaults (ground points linked within 1 m, components under 100 points
# become non-ground) are made for dense data and turn nearly all ground of a
# 0.3 pts/m2 cloud into non-ground.
infer_eval() {
  local tag="$1" ck="$2" truth="$3" dir="$4"
  mkdir -p "$dir"
  run "infer_$tag" "$BIN/terraseg-infer" -q --input "$truth" --output "$dir/pred.las" --checkpoint "$ck" \
      --set threads="$THREADS" --summary || return 1
  run "eval_$tag" "$BIN/terraseg-eval" -q --truth "$truth" --pred "$dir/pred.las" --json "$dir/eval.json" || return 1
  cp "$OUT/logs/eval_$tag.log" "$dir/eval.txt"
  first_table "$dir/eval.txt" > "$dir/eval.md"
  run "render_$tag" "$BIN/terraseg-render" -q "$dir/pred.las" --truth "$truth" --color error --output "$dir/error.png" || true
  if [ "$POST_VARIANT" = 1 ]; then
    mkdir -p "$dir/nogcc"
    run "infer_${tag}_nogcc" "$BIN/terraseg-infer" -q --input "$truth" --output "$dir/nogcc/pred.las" --checkpoint "$ck" \
        --set threads="$THREADS" --set post.ground_components.enabled=false --summary || return 1
    run "eval_${tag}_nogcc" "$BIN/terraseg-eval" -q --truth "$truth" --pred "$dir/nogcc/pred.las" \
        --json "$dir/nogcc/eval.json" || return 1
    cp "$OUT/logs/eval_${tag}_nogcc.log" "$dir/nogcc/eval.txt"
    first_table "$dir/nogcc/eval.txt" > "$dir/nogcc/eval.md"
    run "render_${tag}_nogcc" "$BIN/terraseg-render" -q "$dir/nogcc/pred.las" --truth "$truth" --color error \
        --output "$dir/nogcc/error.png" || true
  fi
}

# ---------------------------------------------------------------- 1. table 1
if want table1; then
  t0=$(now)
  if ! split_ok; then part_fail table1 "the sparse split failed"
  elif [ $CKPT_OK != 1 ]; then part_fail table1 "$(cat "$OUT/checkpoint.error")"
  elif ! m=$(need_bin terraseg-infer terraseg-eval); then part_fail table1 "$m"
  elif infer_eval table1 "$CKPT" "$TEST" "$OUT/table1"; then
    set_status table1 ok
  else
    part_fail table1 "terraseg-infer/terraseg-eval failed (logs/infer_table1.log, logs/eval_table1.log)"
  fi
  echo "$(elapsed "$t0")" > "$OUT/table1/seconds"
fi

# ---------------------------------------------------------------- 2. table 2
# annotate_eval TAG DIR ARGS...: annotate the fine-tuning half, score it.
annotate_eval() {
  local tag="$1" dir="$2"; shift 2
  mkdir -p "$dir"
  run "annotate_$tag" "$BIN/terraseg-annotate" --input "$FT" --output "$dir/annot.las" --explain "$@" || return 1
  cp "$OUT/logs/annotate_$tag.log" "$dir/annotate.txt"
  run "eval_$tag" "$BIN/terraseg-eval" -q --truth "$FT" --pred "$dir/annot.las" --json "$dir/eval.json" || return 1
  cp "$OUT/logs/eval_$tag.log" "$dir/eval.txt"
  first_table "$dir/eval.txt" > "$dir/eval.md"
}
if want table2 || want table3; then
  t0=$(now)
  if ! split_ok; then part_fail table2 "the sparse split failed"
  elif ! m=$(need_bin terraseg-annotate terraseg-eval); then part_fail table2 "$m"
  else
    ok=1
    # (a) the published thresholds as they are, ground from the classification
    annotate_eval t2_published "$OUT/table2/published" --ground-from-classification || ok=0
    # (b) density-scaled thresholds, ground from the classification (labels for table 3)
    annotate_eval t2_density "$OUT/table2/density" --ground-from-classification "${ANNOT_DENSITY[@]}" || ok=0
    # (c) density-scaled, ground from the cloth-simulation filter (no truth used at all)
    annotate_eval t2_filter "$OUT/table2/filter" "${ANNOT_DENSITY[@]}" || ok=0
    # (d) reference: thresholds tuned on the whole sparse file's truth (annotate_real.sh "sparse")
    annotate_eval t2_tuned "$OUT/table2/tuned" --ground-from-classification "${ANNOT_TUNED[@]}" || ok=0
    if [ $ok = 1 ]; then set_status table2 ok; else part_fail table2 "terraseg-annotate/terraseg-eval failed (logs/annotate_t2_*.log)"; fi
  fi
  echo "$(elapsed "$t0")" > "$OUT/table2/seconds"
fi

# ---------------------------------------------------------------- 3. table 3
# finetune TAG LABELS_LAS FREEZE: tiles from the labelled fine-tuning half
# (the southern 80 % of its points train, the northern 20 % validate; both
# carry the same label source; quick mode trains on the south part only and
# validates nothing),
# terraseg-train --init CKPT, then infer + eval on the test half.
prepare_tiles() {
  local tag="$1" labels="$2" dir="$3"
  mkdir -p "$dir"
  run "crop_${tag}_south" "$BIN/terraseg-crop" -q --input "$labels" --output "$dir/train.las" \
      --half south --split-at "$FT_VAL_SPLIT" --report "$dir/train.json" || return 1
  run "crop_${tag}_north" "$BIN/terraseg-crop" -q --input "$labels" --output "$dir/val.las" \
      --half north --split-at "$FT_VAL_SPLIT" --report "$dir/val.json" || return 1
  run "prepare_${tag}_train" "$BIN/terraseg-prepare" -q "$dir/train.las" -o "$dir/train.h5" \
      --set rotations="$FT_ROTATIONS" --set seed="$SEED" $PREPARE_ARGS || return 1
  if [ "$FT_VAL" = 1 ]; then
    run "prepare_${tag}_val" "$BIN/terraseg-prepare" -q "$dir/val.las" -o "$dir/val.h5" \
        --set rotations=1 --set seed="$SEED" $PREPARE_ARGS || return 1
  fi
}
finetune() {
  local tag="$1" tiles="$2" freeze="$3" dir="$OUT/table3/$1"
  rm -rf "$dir/run"
  mkdir -p "$dir"
  local val=()
  [ "$FT_VAL" = 1 ] && val=(--val "$tiles/val.h5")
  run "train_$tag" "$BIN/terraseg-train" --data "$tiles/train.h5" "${val[@]}" --init "$CKPT" $TRAIN_ARGS \
      --stage both --freeze "$freeze" --output "$dir/run" \
      --set epochs="$FT_EPOCHS" --set seed="$SEED" --set threads="$THREADS" \
      --set max_tiles_per_epoch="$FT_MAX_TILES" --set use_rotated_tiles=$([ "$FT_ROTATIONS" -gt 1 ] && echo true || echo false) \
      || return 1
  cp "$dir/run/log.csv" "$dir/train_log.csv" 2>/dev/null
  infer_eval "$tag" "$dir/run/best" "$TEST" "$dir" || return 1
}
if want table3; then
  t0=$(now)
  PREPARE_ARGS=""
  TRAIN_ARGS=""
  # The pre-training's own training config (the --config of the command in
  # the checkpoint's model.yaml), else configs/train.yaml; epochs, seed,
  # threads and tile budget are set here.
  if [ $CKPT_OK = 1 ]; then
    tc=$(grep -m1 '^command:' "$CKPT/model.yaml" | grep -o -- '--config [^ "]*' | head -n 1 | awk '{print $2}')
    if [ -n "$tc" ] && [ -f "$ROOT/$tc" ]; then TRAIN_ARGS="--config $ROOT/$tc"
    elif [ -n "$tc" ] && [ -f "$tc" ]; then TRAIN_ARGS="--config $tc"
    elif [ -f "$ROOT/configs/train.yaml" ]; then TRAIN_ARGS="--config $ROOT/configs/train.yaml"; fi
  fi
  echo "train_args=$TRAIN_ARGS" >> "$OUT/run.env"
  # Tiles must be cut like the pre-training tiles: reuse the pre-training
  # prepare config when the model engineer ships one.
  for pc in "$ROOT/experiments/pretrain_prepare.yaml" "$ROOT/configs/prepare.yaml"; do
    if [ -f "$pc" ]; then PREPARE_ARGS="--config $pc"; break; fi
  done
  if ! split_ok; then part_fail table3 "the sparse split failed"
  elif [ $CKPT_OK != 1 ]; then part_fail table3 "$(cat "$OUT/checkpoint.error")"
  elif ! m=$(need_bin terraseg-crop terraseg-prepare terraseg-train terraseg-infer terraseg-eval); then part_fail table3 "$m"
  elif [ ! -f "$OUT/table2/density/annot.las" ]; then part_fail table3 "no annotation of the fine-tuning half (table 2 failed)"
  else
    ok=1; msgs=""
    if prepare_tiles annot "$OUT/table2/density/annot.las" "$OUT/table3/tiles_annot"; then
      finetune annot_frozen "$OUT/table3/tiles_annot" ground || { ok=0; msgs="$msgs annot_frozen"; }
      finetune annot_unfrozen "$OUT/table3/tiles_annot" none || { ok=0; msgs="$msgs annot_unfrozen"; }
    else
      ok=0; msgs="$msgs tiles_annot"
    fi
    if [ "$TRUTH_VARIANT" = 1 ]; then
      if prepare_tiles truth "$FT" "$OUT/table3/tiles_truth"; then
        finetune truth_frozen "$OUT/table3/tiles_truth" ground || { ok=0; msgs="$msgs truth_frozen"; }
      else
        ok=0; msgs="$msgs tiles_truth"
      fi
    fi
    if [ $ok = 1 ]; then set_status table3 ok; else part_fail table3 "failed steps:$msgs (see logs/)"; fi
  fi
  echo "$(elapsed "$t0")" > "$OUT/table3/seconds"
fi

# ---------------------------------------------------------------- 4. fusion
if want fusion; then
  t0=$(now)
  if ! m=$(need_bin terraseg-bench-fusion terraseg-fuse); then part_fail fusion "$m"
  else
    bash "$ROOT/experiments/repro_fusion.sh" "$BIN" "$DATA" "$OUT/fusion" "$MODE" "$SEED" >> "$OUT/logs/fusion.log" 2>&1
    rc=$?
    printf '%s\t%s\t%s\n' fusion "$(elapsed "$t0")" "$rc" >> "$OUT/timings.tsv"
    if [ $rc = 0 ]; then set_status fusion ok
    else part_fail fusion "experiments/repro_fusion.sh failed: $(tail -n 1 "$OUT/logs/fusion.log")"; fi
  fi
  echo "$(elapsed "$t0")" > "$OUT/fusion/seconds"
fi

# ---------------------------------------------------------------- 5. results
echo "$(elapsed "$T_START")" > "$OUT/total_seconds"
if want results; then
  if bash "$ROOT/experiments/repro_results.sh" "$OUT" > "$OUT/RESULTS-section.md" 2> "$OUT/logs/results.log"; then
    say "results section: $OUT/RESULTS-section.md"
    if [ "$WRITE_RESULTS" = 1 ]; then
      bash "$ROOT/experiments/repro_results.sh" --replace "$ROOT/experiments/RESULTS.md" "$OUT/RESULTS-section.md" \
        && say "updated experiments/RESULTS.md (## Reproducing the published study)"
    fi
  else
    part_fail results "experiments/repro_results.sh failed: $(tail -n 1 "$OUT/logs/results.log")"
  fi
fi

say "total wall time $(cat "$OUT/total_seconds") s ($MODE mode, $(nproc) cores); outputs in $OUT"
for s in "$OUT"/status/*; do
  [ -f "$s" ] && say "  $(basename "$s"): $(cat "$s")"
done
[ "$MODE" = quick ] && say "QUICK MODE figures: reduced fine-tuning ($FT_EPOCHS epochs); not the full reproduction"
exit $FAILED
