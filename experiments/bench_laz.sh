#!/usr/bin/env bash
# LAZ benchmark (experiments/bench_laz.cpp): decode and encode points/s of a
# point-format-1 and a point-format-6 real LAZ beside plain LAS read/write of
# the same points, and the written LAZ size against the upstream LAZ.
#   bash experiments/bench_laz.sh [FORMAT1.laz FORMAT6.laz]
# Env: BIN (build/bin), REPEATS (7). Log: experiments/logs/bench_laz.txt
# OpenMP workers sleep between chunk groups (OMP_WAIT_POLICY=PASSIVE) so that
# the CPU-time column counts decoding, not spinning.
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${BIN:-build/bin}
REPEATS=${REPEATS:-7}
mkdir -p experiments/logs
{
  echo "# $(date -u +%Y-%m-%dT%H:%M:%SZ) $(nproc) cores, load average $(cut -d' ' -f1-3 /proc/loadavg), commit $(git rev-parse --short HEAD 2>/dev/null || echo unknown)"
  echo "# $BIN/terraseg-bench-laz --repeats $REPEATS $*"
  OMP_WAIT_POLICY=${OMP_WAIT_POLICY:-PASSIVE} "$BIN/terraseg-bench-laz" --repeats "$REPEATS" "$@"
} | tee experiments/logs/bench_laz.txt
