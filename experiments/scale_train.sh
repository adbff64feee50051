#!/usr/bin/env bash
# Scale-out of training (RESULTS.md "Scale-out: training"):
#  1. throughput (tiles/s, from log.csv) of terraseg-train as 1 process with 2 torch
#     threads and as 2 ranks (Gloo on loopback) with 1 thread each, same global
#     minibatch (1 x 6 vs 2 x 3), on a store prepared from the Montpellier tiles;
#  2. peak RSS (/usr/bin/time -v) and the loader's own peak resident bytes for
#     several data.max_resident_mb bounds (36 tiles per run, 2 read-ahead workers),
#     and for a store 17x larger (6 files x 4 rotations: 100 tiles, vs 1 file x 1: 6 tiles) at the same bound.
# The throughput numbers of experiments/logs/scale_train.txt came from an earlier run of
# this script with MEM_TILES=12 and bounds 32/32/1024 MiB for part 2 (same log).
# OLD_BIN=<bin of an older build>: also the peak RSS of that trainer (PARTS="mem new" to run both).
# Usage: experiments/scale_train.sh [OUT]   (log: experiments/logs/scale_train.txt)
set -euo pipefail
BIN=${BIN:-build/bin}
REAL=${REAL:-../shared/data/real}
OUT=${1:-experiments/out/scale_train}
LOG=${LOG:-experiments/logs/scale_train.txt}
NICE="nice -n 10"
mkdir -p "$OUT" "$(dirname "$LOG")"
: > "$LOG"
say() { echo "$@" | tee -a "$LOG"; }
say "# scale_train.sh $(date -u +%FT%TZ) $(git rev-parse --short HEAD 2>/dev/null || echo unknown), $(nproc) cores, load average $(cut -d' ' -f1-3 /proc/loadavg)"

mtp=("$REAL"/montpellier/*.las)
[[ -s "$OUT/small.h5" ]] || $NICE "$BIN/terraseg-prepare" --quiet --set rotations=1 --output "$OUT/small.h5" "${mtp[0]}" >/dev/null
[[ -s "$OUT/big.h5" ]] || $NICE "$BIN/terraseg-prepare" --quiet --set rotations=4 --output "$OUT/big.h5" "${mtp[@]}" >/dev/null
say "stores: small.h5 $(du -k "$OUT/small.h5" | cut -f1) KiB, big.h5 $(du -k "$OUT/big.h5" | cut -f1) KiB"

COMMON=(--quiet --set epochs=2 --set lr_schedule=constant --set max_tiles_per_epoch=${TILES:-24} --set prefetch_workers=1)

# tiles/s of the second (warm) epoch, global over the ranks
tps() { awk -F, 'NR==3 {print $16}' "$1/log.csv"; }

# 1. Throughput (PARTS: "throughput mem" by default)
PARTS=${PARTS:-throughput mem}
if [[ " $PARTS " == *" throughput "* ]]; then
rm -rf "$OUT/r1" "$OUT/r2"
$NICE "$BIN/terraseg-train" --data "$OUT/big.h5" --output "$OUT/r1" "${COMMON[@]}" --set threads=2 --set batch_size=6
port=$(( 29600 + RANDOM % 1000 ))
pids=()
for r in 0 1; do
  RANK=$r WORLD_SIZE=2 MASTER_ADDR=127.0.0.1 MASTER_PORT=$port $NICE "$BIN/terraseg-train" --data "$OUT/big.h5" \
    --output "$OUT/r2" "${COMMON[@]}" --set threads=1 --set batch_size=3 & pids+=($!)
done
for p in "${pids[@]}"; do wait "$p"; done
say "throughput 1 process x 2 threads, batch 6: $(tps "$OUT/r1") tiles/s (load average $(cut -d' ' -f1 /proc/loadavg))"
say "throughput 2 ranks x 1 thread, batch 3 each: $(tps "$OUT/r2") tiles/s (load average $(cut -d' ' -f1 /proc/loadavg))"
fi
[[ " $PARTS " == *" mem "* ]] || exit 0

# 2. Memory: peak RSS and the loader's peak for several bounds
mem() {  # name store bound_mb
  rm -rf "$OUT/m_$1"
  /usr/bin/time -v $NICE "$BIN/terraseg-train" --data "$2" --output "$OUT/m_$1" --set threads=2 --set batch_size=6 \
    --set epochs=1 --set lr_schedule=constant --set prefetch_workers=2 --set data.max_resident_mb="$3" \
    --set max_tiles_per_epoch=${MEM_TILES:-36} \
    2> "$OUT/m_$1.err" >/dev/null
  local rss peak
  rss=$(awk -F: '/Maximum resident set size/ {gsub(/ /,"",$2); print $2}' "$OUT/m_$1.err")
  peak=$(sed -n 's/.*tile loader: peak \([0-9]*\) bytes.*/\1/p' "$OUT/m_$1.err")
  say "memory $1 (load $(cut -d' ' -f1 /proc/loadavg)): store $(basename "$2"), bound $3 MiB: loader peak $peak bytes, peak RSS $rss KiB"
}
say "store tiles: small $(h5dump -a /num_tiles "$OUT/small.h5" | awk '/\(0\)/ {print $2}'), big $(h5dump -a /num_tiles "$OUT/big.h5" | awk '/\(0\)/ {print $2}')"
if [[ -n "${OLD_BIN:-}" ]]; then  # the trainer before streaming: every tile of the stores in memory
  rm -rf "$OUT/m_old"
  /usr/bin/time -v $NICE "$OLD_BIN/terraseg-train" --data "$OUT/big.h5" --output "$OUT/m_old" --set threads=2 \
    --set batch_size=6 --set epochs=1 --set lr_schedule=constant --set prefetch_workers=2 \
    --set max_tiles_per_epoch=${MEM_TILES:-36} 2> "$OUT/m_old.err" >/dev/null
  say "memory old trainer (all tiles in memory, load $(cut -d' ' -f1 /proc/loadavg)): store big.h5: peak RSS $(awk -F: '/Maximum resident set size/ {gsub(/ /,"",$2); print $2}' "$OUT/m_old.err") KiB"
  [[ " $PARTS " == *" new "* ]] || exit 0
fi
mem small_b10 "$OUT/small.h5" 10
mem big_b10 "$OUT/big.h5" 10
mem big_b1024 "$OUT/big.h5" 1024
