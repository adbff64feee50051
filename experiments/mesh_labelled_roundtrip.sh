#!/usr/bin/env bash
# Labelled-mesh round trip (issue 17), the README "Meshes" command sequence:
#   terraseg-synth --mesh scene.ply   (labelled PLY: SUM face labels, face and vertex colours;
#                                      its TextureFile comment names a texture that is not there)
#   -> terraseg-mesh-sample           (points carry the face labels as classification + face_index)
#   -> terraseg-infer                 (default checkpoint)
#   -> terraseg-mesh-label            (labels back to faces: PLY with face property "label")
#   -> terraseg-eval --mesh           (scores by point and by face area)
# Every mesh binary gets the same --mesh-config (configs/mesh-sum.yaml: SUM map, require_textures: false).
# Usage: experiments/mesh_labelled_roundtrip.sh [BUILD_DIR] [OUT_DIR]
#   env: SEED (21), STYLE (uav), SIZE_M (80), DENSITY (10 pts/m2), CHECKPOINT (default model)
set -euo pipefail
BUILD=${1:-build}
OUT=${2:-$(mktemp -d /tmp/terraseg-mesh-labelled.XXXXXX)}
BIN="$BUILD/bin"
SEED=${SEED:-21}
STYLE=${STYLE:-uav}
SIZE_M=${SIZE_M:-80}
DENSITY=${DENSITY:-10}
CFG="$(dirname "$0")/../configs/mesh-sum.yaml"
mkdir -p "$OUT"
for b in terraseg-synth terraseg-mesh-sample terraseg-infer terraseg-mesh-label terraseg-eval; do
  [ -x "$BIN/$b" ] || { echo "mesh_labelled_roundtrip: $BIN/$b not built" >&2; exit 1; }
done
CKPT=()
[ -n "${CHECKPOINT:-}" ] && CKPT=(--checkpoint "$CHECKPOINT")
echo "== labelled synthetic mesh: style $STYLE seed $SEED size ${SIZE_M} m (SUM codes)"
"$BIN/terraseg-synth" --output "$OUT/scene.las" --mesh "$OUT/scene.ply" --seed "$SEED" --style "$STYLE" \
  --size-m "$SIZE_M" --set mesh_labels=sum -q | grep -E '^(points|buildings|trees) '
# a tile whose texture did not ship: the header names one, the file is absent
sed -i '0,/^element vertex/s//comment TextureFile scene_texture.jpg\nelement vertex/' "$OUT/scene.ply"
echo "== mesh -> labelled points at $DENSITY pts/m2"
"$BIN/terraseg-mesh-sample" --mesh-config "$CFG" "$OUT/scene.ply" "$OUT/points.las" --density "$DENSITY" -q
echo "== points -> terraseg-infer"
"$BIN/terraseg-infer" --input "$OUT/points.las" --output "$OUT/pred.las" "${CKPT[@]}" -q
echo "== predicted points -> labelled mesh (PLY, face property label)"
"$BIN/terraseg-mesh-label" --mesh-config "$CFG" "$OUT/scene.ply" "$OUT/pred.las" "$OUT/labelled/scene" --output ply -q
echo "== scores by point and by face area"
"$BIN/terraseg-eval" --mesh-config "$CFG" --truth "$OUT/points.las" --pred "$OUT/pred.las" --mesh "$OUT/scene.ply" -q
echo "== files in $OUT"
ls -1 "$OUT" "$OUT/labelled"
