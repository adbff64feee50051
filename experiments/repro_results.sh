#!/usr/bin/env bash
# experiments/repro_results.sh OUT                     -> markdown section on stdout
# experiments/repro_results.sh --replace RESULTS.md SECTION.md
#
# Part 5 of experiments/reproduce.sh. The first form turns the outputs of a
# reproduce.sh run (folder OUT) into the "## Reproducing the published study"
# section: every figure is read from a file the run wrote (terraseg-eval
# tables and JSON, the fusion benchmark's tables); a part that failed is
# reported as missing with its reason. The second form replaces that section
# of RESULTS.md (from its heading to the next "## " heading) by SECTION.md,
# or appends it when absent, leaving every other section untouched.
set -uo pipefail
HEADING="## Reproducing the published study"

if [ "${1:-}" = --replace ]; then
  target="$2"; section="$3"
  [ -f "$section" ] || { echo "repro_results.sh: $section not found" >&2; exit 1; }
  tmp="$target.tmp-$$"
  if [ -f "$target" ] && grep -qxF "$HEADING" "$target"; then
    awk -v h="$HEADING" -v sec="$section" '
      $0 == h { while ((getline l < sec) > 0) print l; skip = 1; next }
      skip && /^## / { skip = 0 }
      !skip { print }' "$target" > "$tmp"
  else
    { [ -f "$target" ] && cat "$target" && echo; cat "$section"; } > "$tmp"
  fi
  mv "$tmp" "$target"
  exit 0
fi

OUT="$1"
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
DATA_REL="../shared/data/real"
env_get() { grep -m1 "^$1=" "$OUT/run.env" 2>/dev/null | cut -d= -f2-; }
status() { cat "$OUT/status/$1" 2>/dev/null || echo "not run"; }
secs() { [ -f "$1" ] && awk '{printf "%.0f s (%.1f min)", $1, $1/60}' "$1" || echo "n/a"; }
# value CLASS KEY eval.json -> number with 3 decimals
# (parsed as JSON: terraseg-eval writes the averages over several lines)
value() {
  python3 -c 'import json, sys
d = json.load(open(sys.argv[3]))
e = d["classes"].get(sys.argv[1]) or d.get(sys.argv[1])
print("%.3f" % e[sys.argv[2]])' "$1" "$2" "$3" 2>/dev/null
}
f1row() {  # f1row LABEL eval.json -> | label | ground F1 | building F1 | tree F1 | weighted F1 | building IoU | tree IoU |
  local j="$2"
  if [ -f "$j" ]; then
    echo "| $1 | $(value ground f1-score "$j") | $(value building f1-score "$j") | $(value tree f1-score "$j") | $(value "weighted avg" f1-score "$j") | $(value building IOU "$j") | $(value tree IOU "$j") |"
  else
    echo "| $1 | missing | missing | missing | missing | missing | missing |"
  fi
}
MODE="$(env_get mode)"
cat <<EOF
$HEADING

Produced by \`$(env_get command)\` (binaries: \`$(env_get bin)\`) on $(env_get date_utc), git $(env_get git_revision),
$(env_get nproc) cores ($(env_get cpu)), $(env_get omp_threads) threads, seed $(env_get seed).
Total wall time: $(secs "$OUT/total_seconds"). Mode: **$MODE**$( [ "$MODE" = quick ] && echo " — QUICK MODE: reduced fine-tuning ($(env_get ft_epochs) epochs, at most $(env_get ft_max_tiles) tiles per epoch, no rotation copies), not the full reproduction")$( [ "$MODE" = full ] && echo " (fine-tuning $(env_get ft_epochs) epochs, $(env_get ft_rotations) rotation copies)").
All outputs (clouds, tile stores, runs, logs, PNGs) are in \`${OUT#$ROOT/}/\` (git-ignored);
the scripts are explained in [experiments/README.md](README.md). The machine is shared by
several jobs, so wall times are upper bounds.

Data (sha256 of the shared files read):

| file | sha256 |
|---|---|
EOF
for f in sparse/semis_2021_0382_6565.las; do
  p="$ROOT/$DATA_REL/$f"
  [ -f "$p" ] && echo "| \`$f\` | \`$(sha256sum "$p" | cut -c1-64)\` |"
done
cat <<EOF

Split (\`terraseg-crop --half west|east\`, x at the median): fine-tuning half = west
($(grep -m1 output_points "$OUT/data/west.json" 2>/dev/null | tr -dc 0-9) points), test half = east
($(grep -m1 output_points "$OUT/data/east.json" 2>/dev/null | tr -dc 0-9) points), split at
x = $(grep -m1 split_value "$OUT/data/west.json" 2>/dev/null | sed 's/.*: \([0-9.]*\).*/\1/' | awk '{printf "%.2f", $1}') (EPSG:2154). Status: $(status split).

EOF
if [ -f "$OUT/checkpoint.path" ]; then
  ck="$(cat "$OUT/checkpoint.path")"
  echo "Pre-trained checkpoint: \`${ck#$ROOT/}\`, sha256 over its files \`$(cat "$OUT/checkpoint.sha256")\`."
  if [ -s "$OUT/checkpoint.meta" ]; then
    echo "Its \`model.yaml\` says:"
    echo
    echo '```'
    cat "$OUT/checkpoint.meta"
    echo '```'
  fi
else
  echo "Pre-trained checkpoint: **missing** — $(cat "$OUT/checkpoint.error" 2>/dev/null || echo "not resolved")."
fi

# ---------------------------------------------------------------- table 1
cat <<EOF

### Table 1 analogue: the pre-trained model on the sparse test half, as it is

\`terraseg-infer --input test_east.las --checkpoint <pre-trained> --output pred.las\`, then
\`terraseg-eval --truth test_east.las --pred pred.las\`. Status: $(status table1). Wall time: $(secs "$OUT/table1/seconds").
Published figures (Table 1 of the paper): not given here.

EOF
if [ -f "$OUT/table1/eval.md" ]; then cat "$OUT/table1/eval.md"; else echo "**Not produced**: $(status table1)."; fi
if [ -f "$OUT/table1/nogcc/eval.md" ]; then
  cat <<EOT

The same model with the ground-components post-processing step off (\`--set post.ground_components.enabled=false\`;
that step links ground points within 1 m and makes components of fewer than 100 points non-ground, defaults made for
dense data; at 0.3 pts/m^2 nearly every ground point is such a component):

EOT
  cat "$OUT/table1/nogcc/eval.md"
fi
[ -f "$OUT/table1/error.png" ] && echo && echo "Error pictures (\`terraseg-render --color error\`): \`${OUT#$ROOT/}/table1/error.png\`, \`${OUT#$ROOT/}/table1/nogcc/error.png\`."

# ---------------------------------------------------------------- table 2
cat <<EOF

### Table 2 analogue: rule-based annotation of the fine-tuning half

\`terraseg-annotate --input finetune_west.las --explain [options]\`, then \`terraseg-eval --truth finetune_west.las\`.
Status: $(status table2). Wall time (four variants): $(secs "$OUT/table2/seconds").
Published figures (the paper's Table 2, on its own coloured photogrammetric data): building F1 0.844, tree F1 0.929;
its other cells are not given here.

| variant | ground F1 | building F1 | tree F1 | weighted F1 | building IoU | tree IoU |
|---|---|---|---|---|---|---|
| published (paper, own coloured data) | not given here | 0.844 | 0.929 | not given here | not given here | not given here |
$(f1row "(a) published thresholds, ground from classification" "$OUT/table2/published/eval.json")
$(f1row "(b) density-scaled thresholds, ground from classification" "$OUT/table2/density/eval.json")
$(f1row "(c) density-scaled, ground from the CSF filter" "$OUT/table2/filter/eval.json")
$(f1row "(d) reference: thresholds tuned on the whole file's truth" "$OUT/table2/tuned/eval.json")

(a) = \`--ground-from-classification\` with configs/annotate.yaml as shipped (60 neighbours in 3 m,
components of 100 points). (b) = (a) + \`--set density.scale_with_density=true --set components.scale_with_density=true\`
(thresholds scaled by measured density / reference density; no threshold was chosen by looking at truth).
(c) = (b) with ground from the cloth-simulation filter instead of the truth classification. The blue-threshold
step is skipped on this file (its RGB fields are all zero), as the annotate log says.
(d) = the \`sparse\` profile of experiments/annotate_real.sh (k = 6 nearest-neighbour features, roughness 0.1,
link 2 m, density-scaled counts), whose thresholds were tuned against the truth of the whole sparse file, test half
included: an upper reference for a labeller who tunes by eye, not used for Table 3.
(b) provides the fine-tuning labels of Table 3.

EOF
for v in published density filter tuned; do
  if [ -f "$OUT/table2/$v/eval.md" ]; then
    echo "Variant $v (full table):"
    echo
    cat "$OUT/table2/$v/eval.md"
    echo
  fi
done
if [ -f "$OUT/table2/density/annotate.txt" ]; then
  echo "Per-step counts of variant (b) (\`--explain\`):"
  echo
  awk '/^\| step/{t=1} t&&/^\|/{print} t&&!/^\|/{exit}' "$OUT/table2/density/annotate.txt"
  echo
fi

# ---------------------------------------------------------------- table 3
cat <<EOF
### Table 3 analogue: fine-tuned on the fine-tuning half, tested on the test half

Labels: the annotation (b) of the fine-tuning half (the published workflow), or its truth (variant).
The fine-tuning half is cut by \`terraseg-crop --half south|north --split-at p80\`: the southern 80 % of its
points give the training tiles, the northern 20 % the validation tiles that pick the best epoch (same
label source; the test half is never seen)$( [ "$(env_get ft_val)" = 0 ] && echo " — in quick mode there is no validation: the epoch with the lowest training loss is kept").
\`terraseg-prepare\` ($(env_get ft_rotations) rotation copies) then
\`terraseg-train --init <pre-trained> --stage both --freeze ground|none --set epochs=$(env_get ft_epochs) --set max_tiles_per_epoch=$(env_get ft_max_tiles) --set seed=$(env_get seed)\`
(training config: $(a="$(env_get train_args)"; [ -n "$a" ] && echo "\`${a#--config $ROOT/}\`" || echo "the trainer's defaults")), then \`terraseg-infer\` + \`terraseg-eval\` on the test half with the run's best checkpoint.
Status: $(status table3). Wall time: $(secs "$OUT/table3/seconds"). Published figures (Table 3 of the paper): not given here.

| model (test half) | ground F1 | building F1 | tree F1 | weighted F1 | building IoU | tree IoU |
|---|---|---|---|---|---|---|
| published (paper) | not given here | not given here | not given here | not given here | not given here | not given here |
$(f1row "Table 1: pre-trained, no fine-tuning" "$OUT/table1/eval.json")
$(f1row "fine-tuned on annotation, G frozen (as published)" "$OUT/table3/annot_frozen/eval.json")
$(f1row "fine-tuned on annotation, G unfrozen" "$OUT/table3/annot_unfrozen/eval.json")
EOF
if [ "$(env_get truth_variant)" = 1 ]; then
  f1row "fine-tuned on truth labels, G frozen" "$OUT/table3/truth_frozen/eval.json"
fi
if [ "$(env_get post_variant)" = 1 ]; then
  f1row "Table 1 model, ground-components step off" "$OUT/table1/nogcc/eval.json"
  f1row "annotation, G frozen, ground-components step off" "$OUT/table3/annot_frozen/nogcc/eval.json"
  f1row "annotation, G unfrozen, ground-components step off" "$OUT/table3/annot_unfrozen/nogcc/eval.json"
  [ "$(env_get truth_variant)" = 1 ] && f1row "truth labels, G frozen, ground-components step off" "$OUT/table3/truth_frozen/nogcc/eval.json"
fi
echo
echo "Inference: the defaults of terraseg-infer (configs/infer.yaml as shipped) unless the row says the ground-components step is off."
echo
for v in annot_frozen annot_unfrozen truth_frozen; do
  if [ -f "$OUT/table3/$v/run/log.csv" ]; then
    echo "$v, validation per epoch (voxel level, labels of the validation tiles; from \`run/log.csv\`):"
    echo
    echo "| epoch | loss | val weighted F1 | val F1 ground | val F1 building | val F1 tree |"
    echo "|---|---|---|---|---|---|"
    awk -F, 'NR>1{printf "| %s | %.4f | %.4f | %.4f | %.4f | %.4f |\n", $1, $3, $6, $7, $8, $9}' "$OUT/table3/$v/run/log.csv"
    echo
  fi
  if [ -f "$OUT/table3/$v/eval.md" ]; then
    echo "$v (full table; checkpoint sha256 \`$(cd "$OUT/table3/$v/run/best" 2>/dev/null && find . -type f | LC_ALL=C sort | xargs sha256sum | sha256sum | cut -c1-16)…\`):"
    echo
    cat "$OUT/table3/$v/eval.md"
    echo
  fi
done
[ "$(status table3)" = ok ] || echo "**Table 3 incomplete**: $(status table3)."

# ---------------------------------------------------------------- fusion
cat <<EOF

### Fusion: Montpellier and Toronto benchmarks

\`experiments/fusion_bench.sh\` (the fusion benchmark: issue-7 setups, rigid pipeline as published vs + non-rigid
field, PCL ICP alone as baseline), then \`terraseg-bench-repro-pictures\` for the pictures. Status: $(status fusion).
Wall time: $(secs "$OUT/fusion/seconds"). The paper's fusion was qualitative; its figures are not given here. Issue 7's
targets: Montpellier RMSE <= 0.10 m and seam-gap p95 <= 0.10 m after the non-rigid step; Toronto: the non-rigid step
cuts the rigid-only seam-gap p95 by >= 70 %.

EOF
if [ -f "$OUT/fusion/fusion_bench.txt" ]; then
  echo '```'
  grep -v '^    \(before\|after\)_' "$OUT/fusion/fusion_bench.txt" | grep -v '^run [0-9]: wall' | grep -v '"seconds"'
  echo '```'
fi
for c in montpellier toronto; do
  if [ -f "$OUT/fusion/$c/pictures.md" ]; then
    echo
    echo "$c, per stage (seam gap recomputed from all UAV ground points by the picture tool, beside the pipeline's own; RMSE of the UAV points against the truth):"
    echo
    grep '^|' "$OUT/fusion/$c/pictures.md"
    echo
    echo "Pictures: \`${OUT#$ROOT/}/fusion/$c/pictures/pair_<k>_<stage>.png\` (top view: city grey, UAV orange; below, a 3 m"
    echo "profile strip: city blue, UAV orange) and \`seam_<k>_<stage>.png\` (UAV minus city ground per cell, blue below / red above,"
    echo "saturating at the bar's ends) for the stages before_coarse, after_coarse, after_icp_full, after_icp_crop, after_ground, after_nonrigid."
  fi
done

# ---------------------------------------------------------------- reading
echo
echo "### Reading"
echo
if [ -f "$ROOT/experiments/repro_reading.md" ] && [ "$MODE" = full ]; then
  cat "$ROOT/experiments/repro_reading.md"
else
  echo "(No reading for this run: the reading in experiments/repro_reading.md is about the full run.)"
fi
echo
