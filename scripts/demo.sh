#!/usr/bin/env bash
# The README's first command: install + build, then the main job end to end:
#   1. terraseg-synth   a synthetic labelled city (aircraft style, with RGB)
#   2. terraseg-infer   segment it with the shipped models, as a user would: without --checkpoint it picks
#                       models/colour for this coloured scene (models/default for uncoloured input)
#   3. terraseg-eval    the evaluation table (prediction vs the scene's labels)
#   4. terraseg-render  a PNG of the result (top view, class colours) and of the errors
# Outputs go to experiments/out/demo/ (git-ignored; or $DEMO_OUT). Options: DEMO_POINTS (default 400000),
# DEMO_SEED (default 7), SKIP_BUILD=1 to reuse an existing build/, FULL_BUILD=1 for scripts/build.sh, BIN (default build/bin),
# CKPT (a checkpoint to use instead of terraseg-infer's own choice, e.g. models/default).
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT="$(pwd)"
OUT="${DEMO_OUT:-$ROOT/experiments/out/demo}"
POINTS="${DEMO_POINTS:-400000}"
SEED="${DEMO_SEED:-7}"
T0=$(date +%s)

if [ "${SKIP_BUILD:-0}" != "1" ]; then
  if [ "${FULL_BUILD:-0}" = "1" ]; then
    bash scripts/build.sh
  else
    # Same as scripts/build.sh, but only the four binaries the demo runs
    # (keeps a cold 2-core build short; FULL_BUILD=1 builds everything).
    bash scripts/setup.sh
    cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null
    cmake --build build -j "${JOBS:-$(nproc)}" --target terraseg-synth terraseg-infer terraseg-eval terraseg-render
  fi
fi
BIN="${BIN:-$ROOT/build/bin}"
CKPT="${CKPT:-}"
for b in terraseg-synth terraseg-infer terraseg-eval terraseg-render; do
  [ -x "$BIN/$b" ] || { echo "demo: $BIN/$b was not built" >&2; exit 1; }
done
if [ -n "$CKPT" ]; then NEED=("$CKPT"); else NEED=("$ROOT/models/default" "$ROOT/models/colour"); fi
for c in "${NEED[@]}"; do
  [ -f "$c/model.yaml" ] || { echo "demo: the checkpoint $c is missing (see models/README.md)" >&2; exit 1; }
done
mkdir -p "$OUT"

echo "== 1/4 synthetic scene: $POINTS points, seed $SEED" >&2
"$BIN/terraseg-synth" --output "$OUT/scene.las" --seed "$SEED" --style aircraft --points "$POINTS" --quiet

echo "== 2/4 segmentation (${CKPT:-terraseg-infer picks the checkpoint from the input: model.colour auto})" >&2
T1=$(date +%s)
"$BIN/terraseg-infer" --input "$OUT/scene.las" --output "$OUT/segmented.las" ${CKPT:+--checkpoint "$CKPT"}
T2=$(date +%s)

echo "== 3/4 evaluation (truth = the synthetic labels)" >&2
"$BIN/terraseg-eval" --truth "$OUT/scene.las" --pred "$OUT/segmented.las" --json "$OUT/eval.json"

echo "== 4/4 pictures" >&2
"$BIN/terraseg-render" "$OUT/segmented.las" --output "$OUT/segmented.png" --view top --color class
"$BIN/terraseg-render" "$OUT/segmented.las" --output "$OUT/errors.png" --view top --color error --truth "$OUT/scene.las"

echo "demo: done in $(( $(date +%s) - T0 )) s (segmentation $(( T2 - T1 )) s)." >&2
echo "demo: wrote $OUT/segmented.las, $OUT/eval.json, $OUT/segmented.png, $OUT/errors.png" >&2
