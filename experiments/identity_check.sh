#!/usr/bin/env bash
# Byte-identity of two builds' outputs (a refactoring must not change them):
#   experiments/identity_check.sh OLD_BIN NEW_BIN OUT_DIR [quick]
# Runs both builds on the same inputs and compares the files byte for byte:
#   1. terraseg-infer on the validation tile montpellier/77055_627760.las
#   2. terraseg-synth (seed 7) and terraseg-infer on that synthetic scene
#   3. terraseg-annotate on every montpellier/ tile: ground from the PMF filter
#      (the default) and ground from the classification
#   4. a PLY file read and written as LAS (terraseg-crop, no filter);
#      terraseg-prepare (HDF5 voxel tiles) of one montpellier/ tile, compared
#      with h5dump (the file bytes hold HDF5 object times)
#   5. the terraseg-fuse reports of the Montpellier fusion benchmark
#      (terraseg-bench-fusion run), compared as JSON values without "seconds"
# Both builds use the same checkpoint (models/default of this tree, or CK=DIR).
# Prints one line per comparison, "identical" or "DIFFERENT", and exits 1 on
# any difference. "quick" skips step 5 (minutes on a shared machine).
set -uo pipefail
OLD="$(cd "$1" && pwd)"; NEW="$(cd "$2" && pwd)"; OUT="$3"; QUICK="${4:-}"
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
R="$ROOT/../shared/data/real"
CK="${CK:-$ROOT/models/default}"  # CK=DIR overrides the checkpoint
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-2} OMP_WAIT_POLICY=${OMP_WAIT_POLICY:-passive}
mkdir -p "$OUT/old" "$OUT/new"
fail=0
same() {  # same LABEL FILE_OLD FILE_NEW
  if cmp -s "$2" "$3"; then echo "identical  $1 ($(stat -c %s "$2") bytes)"; else echo "DIFFERENT  $1"; fail=1; fi
}
run_both() {  # run_both NAME CMD... (CMD uses @BIN@ and @OUT@)
  local name=$1; shift
  for side in old new; do
    local bin=$OLD; [ $side = new ] && bin=$NEW
    local cmd=("${@//@BIN@/$bin}")
    cmd=("${cmd[@]//@OUT@/$OUT/$side}")
    "${cmd[@]}" > "$OUT/$side/$name.log" 2>&1 || { echo "FAILED     $name ($side): $(tail -1 "$OUT/$side/$name.log")"; fail=1; }
  done
}
VAL=$R/montpellier/77055_627760.las
run_both infer_val @BIN@/terraseg-infer -q -c "$CK" -i "$VAL" -o @OUT@/infer_val.las
same "terraseg-infer validation tile" "$OUT/old/infer_val.las" "$OUT/new/infer_val.las"

run_both synth @BIN@/terraseg-synth -q --seed 7 --size-m 120 -o @OUT@/synth.las
same "terraseg-synth scene (seed 7)" "$OUT/old/synth.las" "$OUT/new/synth.las"
run_both infer_synth @BIN@/terraseg-infer -q -c "$CK" -i "$OUT/old/synth.las" -o @OUT@/infer_synth.las
same "terraseg-infer synthetic scene" "$OUT/old/infer_synth.las" "$OUT/new/infer_synth.las"

for f in "$R"/montpellier/*.las; do
  b=$(basename "$f" .las)
  run_both "annot_pmf_$b" @BIN@/terraseg-annotate -q --input "$f" --output "@OUT@/annot_pmf_$b.las"
  same "terraseg-annotate (PMF ground) $b" "$OUT/old/annot_pmf_$b.las" "$OUT/new/annot_pmf_$b.las"
  run_both "annot_cls_$b" @BIN@/terraseg-annotate -q --ground-from-classification --input "$f" --output "@OUT@/annot_cls_$b.las"
  same "terraseg-annotate (ground from classification) $b" "$OUT/old/annot_cls_$b.las" "$OUT/new/annot_cls_$b.las"
done

# PLY reading (the PLY reader) through terraseg-crop to LAS, whole file.
PLY=$R/rgb/redrocks_drone_photogrammetry.ply
if [ -f "$PLY" ]; then
  run_both ply_read @BIN@/terraseg-crop -q --input "$PLY" --output @OUT@/ply_read.las --bbox=-1e9,-1e9,1e9,1e9
  same "PLY read (terraseg-crop PLY -> LAS)" "$OUT/old/ply_read.las" "$OUT/new/ply_read.las"
fi

run_both prepare @BIN@/terraseg-prepare -q -o @OUT@/tiles.h5 "$R/montpellier/77050_627755.las"
for side in old new; do h5dump "$OUT/$side/tiles.h5" > "$OUT/$side/tiles.h5.txt" 2>&1; done
sed -i '1d' "$OUT/old/tiles.h5.txt" "$OUT/new/tiles.h5.txt"  # the HDF5 "file" line names the path
same "terraseg-prepare tiles (h5dump)" "$OUT/old/tiles.h5.txt" "$OUT/new/tiles.h5.txt"

if [ "$QUICK" != quick ]; then
  M=$R/montpellier
  for side in old new; do
    bin=$OLD; [ $side = new ] && bin=$NEW
    mkdir -p "$OUT/$side/fusion"
    "$bin/terraseg-bench-fusion" run --uav-source "$M"/*.las --out "$OUT/$side/fusion" \
      --crop-center 770575 6277550 --crop-size 70 50 --offset 5 5 1 --yaw 3 --bowl 1.0 \
      --uav-noise 0.02 --city-density 1 --city-noise 0.05 --seed 1 > "$OUT/$side/fusion.log" 2>&1 \
      || { echo "FAILED     fusion benchmark ($side)"; fail=1; }
  done
  for rep in "$OUT"/old/fusion/report_*.json; do
    n=$(basename "$rep")
    if python3 - "$rep" "$OUT/new/fusion/$n" <<'PY'
import json, sys
def strip(v):
    if isinstance(v, dict):
        return {k: strip(x) for k, x in v.items() if k != "seconds"}
    if isinstance(v, list):
        return [strip(x) for x in v]
    return v
def diff(a, b, path, out):  # paths where the two documents differ
    if isinstance(a, dict) and isinstance(b, dict):
        for k in list(a) + [k for k in b if k not in a]:
            if k not in b: out.append(f"{path}/{k}: only in old")
            elif k not in a: out.append(f"{path}/{k}: only in new")
            else: diff(a[k], b[k], f"{path}/{k}", out)
    elif isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        for i, (x, y) in enumerate(zip(a, b)): diff(x, y, f"{path}[{i}]", out)
    elif a != b:
        out.append(f"{path}: {json.dumps(a)[:60]} -> {json.dumps(b)[:60]}")
a, b = (strip(json.load(open(p))) for p in sys.argv[1:3])
d = []
diff(a, b, "", d)
for line in d[:12]: print("           differs " + line)
if len(d) > 12: print(f"           ... {len(d) - 12} more")
sys.exit(0 if not d else 1)
PY
    then echo "identical  terraseg-fuse report $n (values, timings aside)"; else echo "DIFFERENT  terraseg-fuse report $n"; fail=1; fi
    t=${n#report_}; t=${t%.json}; same "terraseg-fuse output uav_$t.las" "$OUT/old/fusion/uav_$t.las" "$OUT/new/fusion/uav_$t.las"
  done
fi
exit $fail
