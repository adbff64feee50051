#!/usr/bin/env bash
# Step 0 of the post-processing (post.ground_hybrid: the project's PMF decides the ground on tiles
# below 5 pts/m^2, model G keeps its confident ground) against the default output, on:
#   isprs/samp11, samp12 (ISPRS total ground error, terraseg-eval --ground-errors, beside the
#   project's own PMF: 11.11% / 4.04%, RESULTS.md ## Rule-based annotation), with p_reject 0 / 0.02 / 0.05;
#   and ground / building / tree / weighted F1 on sparse/ (0.3 pts/m^2), toronto/ttp_2015,
#   regions/pyrenees and the held-out montpellier tile 77055_627760 (denser than the gate: unchanged).
#   bash experiments/ground_hybrid.sh > experiments/logs/ground_hybrid.txt
# Env: BIN (build/bin), CKPT (models/default), REAL (../shared/data/real), OUT (experiments/out/ground_hybrid)
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${BIN:-build/bin}
CKPT=${CKPT:-models/default}
REAL=${REAL:-../shared/data/real}
OUT=${OUT:-experiments/out/ground_hybrid}
mkdir -p "$OUT"
echo "# $(date -u +%FT%TZ) checkpoint $CKPT, git $(git rev-parse --short HEAD)"
echo "## ISPRS total ground error (%) [type I, type II]"
echo "| sample | default (hybrid off) | hybrid p_reject 0 (its default) | hybrid p_reject 0.02 | hybrid p_reject 0.05 |"
echo "|---|---|---|---|---|"
for s in samp11 samp12; do
  row="| $s"
  for v in off 0 0.02 0.05; do
    opt=()
    [[ $v != off ]] && opt=(--set post.ground_hybrid.enabled=true --set "post.ground_hybrid.p_reject=$v")
    "$BIN/terraseg-infer" -q -c "$CKPT" -i "$REAL/isprs/$s.las" -o "$OUT/$s.$v.las" "${opt[@]}"
    e=$("$BIN/terraseg-eval" -q --truth "$REAL/isprs/$s.las" --pred "$OUT/$s.$v.las" --ground-errors | tail -1)
    row+=" | $(echo "$e" | awk -F'|' '{gsub(/ /,""); printf "%s [%s, %s]", $6, $4, $5}')"
  done
  echo "$row |"
done
echo
echo "## F1 (terraseg-eval), default vs hybrid on (p_reject 0)"
echo "| file | variant | ground F1 | building F1 | tree F1 | weighted F1 | output identical |"
echo "|---|---|---|---|---|---|---|"
for f in sparse/semis_2021_0382_6565 toronto/ttp_2015 regions/pyrenees_698000_6259242 montpellier/77055_627760; do
  n=$(basename "$f")
  for v in off on; do
    opt=()
    [[ $v == on ]] && opt=(--set post.ground_hybrid.enabled=true)
    "$BIN/terraseg-infer" -q -c "$CKPT" -i "$REAL/$f.las" -o "$OUT/$n.$v.las" "${opt[@]}"
    "$BIN/terraseg-eval" -q --truth "$REAL/$f.las" --pred "$OUT/$n.$v.las" --json "$OUT/$n.$v.json" > /dev/null
    same=""
    [[ $v == on ]] && { cmp -s "$OUT/$n.off.las" "$OUT/$n.on.las" && same=yes || same=no; }
    python3 - "$OUT/$n.$v.json" "$n" "$v" "$same" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
c = d["classes"]
f = lambda k: f'{c[k]["f1-score"]:.3f}' if k in c and c[k]["# points"] >= 2000 else "—"
print(f'| {sys.argv[2]} | {sys.argv[3]} | {f("ground")} | {f("building")} | {f("tree")} | {d["weighted avg"]["f1-score"]:.3f} | {sys.argv[4]} |')
PY
  done
done
rm -f "$OUT"/*.las
