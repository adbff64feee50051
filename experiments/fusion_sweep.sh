#!/usr/bin/env bash
# Fusion robustness sweep (issue 18): random cases cut from several real files
# (montpellier, montpellier_dense/mnx_bridge, delft, stbarth, rgb/lidarprod,
# sparse) within the capture range: horizontal offsets <= 30 m, vertical <= 10 m,
# yaw <= 15 deg, bowls <= 1.5 m, city densities 0.3-4 pts/m2, UAV crops 60-150 m.
# Each case is fused in memory with the default configs/fuse.yaml settings.
#   experiments/fusion_sweep.sh [BUILD_DIR] [CASES] [SEED] [--set k=v ...]
# Writes the table to stdout; RESULTS.md ("Fusion robustness") quotes
# experiments/logs/fusion_sweep_seed<SEED>.log.
set -euo pipefail
cd "$(dirname "$0")/.."
B=${1:-build}/bin
CASES=${2:-36}
SEED=${3:-2}
shift $(( $# < 3 ? $# : 3 ))
export OMP_WAIT_POLICY=${OMP_WAIT_POLICY:-passive}
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-2}
echo "== fusion sweep: $CASES cases, seed $SEED, $OMP_NUM_THREADS threads, load average $(cut -d' ' -f1-3 /proc/loadavg)"
"$B/terraseg-bench-fusion" sweep --data ../shared/data/real --cases "$CASES" --seed "$SEED" "$@"
