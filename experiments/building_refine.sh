#!/usr/bin/env bash
# Post-processing step 1b (post.building_refine: planar roof segments -> building, non-planar
# multi-return points away from roofs -> tree; infer/building_refine.hpp) off and on, with the same
# checkpoint, on every labelled region of ../shared/data/real: terraseg-infer, then terraseg-eval per
# region (2 ground, 6 building, 3/4/5 tree; other codes ignored; a class is reported where it has
# >= 2,000 truth points). delft/ has no separate vegetation class (ground + building only); isprs/
# (ground vs object) is left out: the step does not touch ground.
# Prints per region F1 per class and weighted F1 per variant, the mean and the worst region (over the
# regions the checkpoint did not train on, and over all), and the step's CPU seconds per point.
#   bash experiments/building_refine.sh > experiments/logs/building_refine.txt
# Env: BIN (build/bin), CKPT (models/default), REAL (../shared/data/real),
#      OUT (experiments/out/building_refine), TRAINED_ON (regions the checkpoint saw in training;
#      default: those of the shipped model), VARIANTS ("name=opt,opt;name=..." extra variants beside
#      off and on, each a list of --set assignments), KEEP=1 (keep the predicted clouds), RESUME=1
#      (keep the predictions an interrupted run of the same OUT finished), UNITS (a subset).
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${BIN:-build/bin}
CKPT=${CKPT:-models/default}
REAL=${REAL:-../shared/data/real}
OUT=${OUT:-experiments/out/building_refine}
TRAINED_ON=${TRAINED_ON:-"montpellier fr_bat fr_centre fr_bridge stbarth"}
mkdir -p "$OUT"

source experiments/regions.sh   # UNIT: scoring unit -> files (the cwd is the repository root)
UNITS=${UNITS:-"warsaw rgb_sample_c corsica rgb_lidarprod delft stbarth montpellier fr_bat fr_centre fr_bridge rgb_autzen sparse toronto pyrenees savoie mississippi"}

declare -A VAR=([off]="post.building_refine.enabled=false" [on]="post.building_refine.enabled=true")
NAMES="off on"
IFS=';' read -ra extra <<< "${VARIANTS:-}"
for v in "${extra[@]}"; do
  [[ -z "$v" ]] && continue
  VAR[${v%%=*}]="post.building_refine.enabled=true,${v#*=}"
  NAMES+=" ${v%%=*}"
done

echo "# $(date -u +%FT%TZ) checkpoint $CKPT ($(git log -1 --format=%h -- "$CKPT" 2>/dev/null || echo '?')), git $(git rev-parse --short HEAD)$(git diff --quiet HEAD -- infer || echo '+dirty')"
echo "# binaries $BIN; load at start: $(uptime)"
[[ "${RESUME:-0}" == 1 ]] && echo "# RESUME=1: predictions already in $OUT from an interrupted run of the same binary are kept"
for name in $NAMES; do echo "# variant $name: ${VAR[$name]}"; done
# Units outer, variants inner (every finished unit has all its variants); small dense units first.
for u in $UNITS; do
  for name in $NAMES; do
    sets=()
    IFS=',' read -ra kv <<< "${VAR[$name]}"
    for a in "${kv[@]}"; do sets+=(--set "$a"); done
    truth=() pred=()
    mkdir -p "$OUT/$name"
    for f in ${UNIT[$u]}; do
      p="$OUT/$name/$(basename "$f")"
      # RESUME=1: a prediction whose summary exists is kept (an interrupted run goes on where it stopped)
      if [[ "${RESUME:-0}" != 1 || ! -s "$p.summary.txt" || ! -s "$p" ]]; then
        "$BIN/terraseg-infer" -q --summary -c "$CKPT" -i "$REAL/$f" -o "$p" "${sets[@]}" > "$p.summary.txt"
      fi
      truth+=(--truth "$REAL/$f"); pred+=(--pred "$p")
    done
    "$BIN/terraseg-eval" -q "${truth[@]}" "${pred[@]}" --json "$OUT/$name/$u.json" > /dev/null
  done
  echo "# $(date -u +%T) $u done" >&2
done
FILES=""
for u in $UNITS; do for f in ${UNIT[$u]}; do FILES+=" $(basename "$f")"; done; done
python3 - "$OUT" "$NAMES" "$UNITS" "$TRAINED_ON" "$FILES" <<'PY'
import json, os, re, sys
out, names, units, trained = sys.argv[1], sys.argv[2].split(), sys.argv[3].split(), set(sys.argv[4].split())
files = sys.argv[5].split()
MIN = 2000
def score(name, u):
    d = json.load(open(os.path.join(out, name, u + ".json")))
    c = d["classes"]
    f = {k: (c[k]["f1-score"] if k in c and c[k]["# points"] >= MIN else None) for k in ("ground", "building", "tree")}
    return f, d["weighted avg"]["f1-score"], d["points"]
fmt = lambda v: "—" if v is None else f"{v:.3f}"
S = {n: {u: score(n, u) for u in units} for n in names}
print("\n## Per region (weighted F1 delta against off)")
print("| region | scored points | variant | ground F1 | building F1 | tree F1 | weighted F1 | delta |")
print("|---|---|---|---|---|---|---|---|")
for u in units:
    note = " (trained on)" if u in trained else ""
    for n in names:
        f, w, pts = S[n][u]
        d = w - S["off"][u][1]
        print(f"| {u}{note} | {pts} | {n} | {fmt(f['ground'])} | {fmt(f['building'])} | {fmt(f['tree'])} | {w:.3f} | {d:+.3f} |")
print("\n## Summary: weighted F1 over regions (mean, worst region), mean building / tree F1 where scored")
print("| variant | regions | mean weighted F1 | worst region | mean building F1 | mean tree F1 | regions better / worse (by > 0.001) |")
print("|---|---|---|---|---|---|---|")
for label, us in (("held out for the checkpoint", [u for u in units if u not in trained]), ("all", units)):
    for n in names:
        if not us:
            continue
        ws = [(S[n][u][1], u) for u in us]
        mean = sum(w for w, _ in ws) / len(ws)
        worst = min(ws)
        b = [S[n][u][0]["building"] for u in us if S[n][u][0]["building"] is not None]
        t = [S[n][u][0]["tree"] for u in us if S[n][u][0]["tree"] is not None]
        better = sum(S[n][u][1] > S["off"][u][1] + 1e-3 for u in us)
        worse = sum(S[n][u][1] < S["off"][u][1] - 1e-3 for u in us)
        avg = lambda v: f"{sum(v) / len(v):.3f} ({len(v)})" if v else "—"
        print(f"| {n} | {label} ({len(us)}) | {mean:.4f} | {worst[1]} {worst[0]:.3f} | {avg(b)} | {avg(t)} | {better} / {worse} |")
print("\n## Cost of the step (CPU seconds of the worker threads, from terraseg-infer --summary, all files)")
print("| variant | points | post-processing cpu s | refine cpu s | refine µs per point | ->building | ->tree | tiles run / too sparse |")
print("|---|---|---|---|---|---|---|---|")
for n in names:
    pts = post = ref = tb = tt = tr = ts = 0
    for fn in files:
        s = open(os.path.join(out, n, fn + ".summary.txt")).read()
        pts += int(re.search(r"^points (\d+)", s, re.M).group(1))
        post += float(re.search(r"post-processing ([\d.]+)", s).group(1))
        ref += float(re.search(r"refine ([\d.]+),", s).group(1))
        m = re.search(r"refine ->building (\d+) ->tree (\d+) \(tiles (\d+), too sparse (\d+)\)", s)
        tb += int(m.group(1)); tt += int(m.group(2)); tr += int(m.group(3)); ts += int(m.group(4))
    print(f"| {n} | {pts} | {post:.2f} | {ref:.2f} | {1e6 * ref / max(pts, 1):.2f} | {tb} | {tt} | {tr} / {ts} |")
PY
echo
echo "# load at end: $(uptime)"
[[ "${KEEP:-0}" == 1 ]] || rm -f "$OUT"/*/*.las
