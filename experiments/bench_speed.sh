#!/usr/bin/env bash
# Issue #13 Deliver 3 ("cost follows points"): one run, side by side, of terraseg-infer (default config,
# the checkpoint CKPT, THREADS threads) on
#   sparse  real sparse/semis_2021_0382_6565.las (750 x 1000 m, 0.29 pts/m^2)
#   dense   real $DENSE (default montpellier_dense/mnx_crop_2.las)
#   synth2M the dense synthetic scene: terraseg-synth --points 2000000 --style aircraft --seed 1
# REPS runs each (interleaved, so that a change of machine load hits all three alike), reporting the
# medians of wall seconds, points/s, CPU-seconds (user + sys, GNU time) per point, and the ratios
# sparse / dense of wall and CPU time per point; then one run on the 20M-point synthetic scene
# (same generator, --points 20000000) for its peak RSS (GNU time -v "Maximum resident set size").
# The first run of each input also prints terraseg-infer's --summary (where the time goes).
# The load (uptime) is printed before and after.
#   bash experiments/bench_speed.sh > experiments/logs/bench_speed.txt
# Env: BIN (build/bin), CKPT (models/default), REAL (../shared/data/real), OUT (experiments/out/bench_speed),
#      REPS (3), THREADS (2), DENSE (montpellier_dense/mnx_crop_2), EXTRA (extra terraseg-infer options),
#      BIG (20000000; 0 = skip the RSS run)
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${BIN:-build/bin}
CKPT=${CKPT:-models/default}
REAL=${REAL:-../shared/data/real}
OUT=${OUT:-experiments/out/bench_speed}
REPS=${REPS:-3}
THREADS=${THREADS:-2}
DENSE=${DENSE:-montpellier_dense/mnx_crop_2}
BIG=${BIG:-20000000}
read -r -a EXTRA_OPTS <<< "${EXTRA:-}"
mkdir -p "$OUT"
synth() {  # N -> cached scene path
  local f="$OUT/synth_$1.las"
  [[ -s "$f" ]] || "$BIN/terraseg-synth" --output "$f" --seed 1 --style aircraft --points "$1" --quiet > "$OUT/synth_$1.txt"
  echo "$f"
}
declare -A FILE
FILE[sparse]="$REAL/sparse/semis_2021_0382_6565.las"
FILE[dense]="$REAL/$DENSE.las"
FILE[synth2M]=$(synth 2000000)
NAMES=(sparse dense synth2M)
echo "# $(date -u +%FT%TZ) git $(git rev-parse --short HEAD)$(git diff --quiet HEAD -- . || echo '+changes'), checkpoint $CKPT, $THREADS threads, $REPS reps, extra: ${EXTRA:-none}"
echo "# load before: $(uptime)"
echo "# cpu: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //')"
run() {  # name rep -> appends "wall cpu rss" to $OUT/name.runs
  local n=$1 r=$2 sum=()
  [[ $r == 1 ]] && sum=(--summary)
  /usr/bin/time -f "%e %U %S %M" -o "$OUT/$n.time" "$BIN/terraseg-infer" -q -c "$CKPT" -i "${FILE[$n]}" \
    -o "$OUT/$n.out.las" --set "threads=$THREADS" "${EXTRA_OPTS[@]}" "${sum[@]}" > "$OUT/$n.summary.$r"
  awk '{printf "%s %.3f %s\n", $1, $2 + $3, $4}' "$OUT/$n.time" >> "$OUT/$n.runs"
}
for n in "${NAMES[@]}"; do rm -f "$OUT/$n.runs"; done
for r in $(seq 1 "$REPS"); do
  for n in "${NAMES[@]}"; do run "$n" "$r"; done
done
for n in "${NAMES[@]}"; do
  echo "## $n: ${FILE[$n]}"
  sed 's/^/  /' "$OUT/$n.summary.1"
done
python3 - "$OUT" "${NAMES[@]}" <<'PY'
import statistics as st, struct, sys
out, names = sys.argv[1], sys.argv[2:]
def points(path):  # LAS header point count (1.4: 64-bit field)
    h = open(path, "rb").read(375)
    minor = h[25]
    n = struct.unpack_from("<I", h, 107)[0]
    return struct.unpack_from("<Q", h, 247)[0] if minor >= 4 and n == 0 else n
rows = {}
for n in names:
    runs = [list(map(float, l.split())) for l in open(f"{out}/{n}.runs")]
    src = open(f"{out}/{n}.summary.1").read()
    npts = int(src.split("points ")[1].split(",")[0])
    wall = st.median(r[0] for r in runs); cpu = st.median(r[1] for r in runs)
    rows[n] = (npts, wall, cpu, max(r[2] for r in runs), [r[0] for r in runs])
print("| input | points | wall s (median; all) | points/s (wall) | CPU-s (median) | CPU-us / point | CPU share | peak RSS MB |")
print("|---|---|---|---|---|---|---|---|")
for n, (npts, wall, cpu, rss, walls) in rows.items():
    print(f"| {n} | {npts:,} | {wall:.2f} ({', '.join(f'{w:.2f}' for w in walls)}) | {npts / wall:,.0f} | {cpu:.2f} | "
          f"{1e6 * cpu / npts:.2f} | {100 * cpu / wall:.0f} % | {rss / 1024:.0f} |")
s, d = rows["sparse"], rows["dense"]
print(f"ratio sparse / dense, time per point: wall {(s[1] / s[0]) / (d[1] / d[0]):.2f}x, CPU {(s[2] / s[0]) / (d[2] / d[0]):.2f}x")
PY
if [[ $BIG -gt 0 ]]; then
  big=$(synth "$BIG")
  /usr/bin/time -v "$BIN/terraseg-infer" -q -c "$CKPT" -i "$big" -o "$OUT/big.out.las" --set "threads=$THREADS" \
    "${EXTRA_OPTS[@]}" --summary > "$OUT/big.summary" 2> "$OUT/big.time"
  echo "## synth $BIG: $big"
  sed 's/^/  /' "$OUT/big.summary"
  grep -E "Maximum resident set size|Elapsed \(wall clock\)|Percent of CPU" "$OUT/big.time" | sed 's/^\s*/  /'
  rss_kb=$(grep "Maximum resident set size" "$OUT/big.time" | awk '{print $NF}')
  echo "peak RSS on $BIG points (GNU time): $(( rss_kb / 1024 )) MB"
fi
rm -f "$OUT"/*.out.las
echo "# load after: $(uptime)"
