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
python3 - "$OUT" $VARIANTS <<'PY'
import json, os, sys
sys.path.insert(0, "experiments")
from cross_region_summary import isprs_errors  # noqa: E402
out, variants = sys.argv[1], sys.argv[2:]
def folds(d):
    return [(l.split("\t")[0], l.rstrip("\n").split("\t")[1].split()) for l in open(os.path.join(d, "folds.tsv"))]
rows, isprs = {}, {}
for v in variants:
    d = os.path.join(out, v)
    for k, units in folds(d):
        for u in units:
            p = os.path.join(d, f"fold{k}", "eval", f"{u}.json")
            if os.path.exists(p):
                rows.setdefault(u, {})[v] = json.load(open(p))["weighted avg"]["f1-score"]
    e = isprs_errors(os.path.join(d, "fold1", "eval"))
    isprs[v] = " / ".join(f"{e[s]:.2f}" if s in e else "-" for s in ("samp11", "samp12"))
print("| held-out unit | " + " | ".join(variants) + " |")
print("|---|" + "---|" * len(variants))
for u, r in rows.items():
    print(f"| {u} | " + " | ".join(f"{r[v]:.3f}" if v in r else "—" for v in variants) + " |")
means = {v: sum(r[v] for r in rows.values()) / len(rows) for v in variants}
worst = {v: min((r[v], u) for u, r in rows.items()) for v in variants}
print("| **mean** | " + " | ".join(f"**{means[v]:.3f}**" for v in variants) + " |")
print("| worst | " + " | ".join(f"{worst[v][1]} {worst[v][0]:.3f}" for v in variants) + " |")
print("| ISPRS samp11 / samp12 total error % | " + " | ".join(isprs[v] for v in variants) + " |")
PY
