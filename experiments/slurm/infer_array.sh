#!/usr/bin/env bash
# Catalog inference as a Slurm job array: task I of N labels shard I/N of the
# catalog (terraseg-infer reads SLURM_ARRAY_TASK_ID / SLURM_ARRAY_TASK_COUNT),
# points-balanced, with the neighbouring files' halo points as context. Every
# task runs with --resume, so a requeued or re-submitted task skips the
# outputs already complete and recomputes the rest to the same bytes.
#
#   sbatch --array=0-15 experiments/slurm/infer_array.sh 'tiles/*.las' labelled/ [terraseg-infer options]
#   terraseg-manifest --output-dir labelled/     # after the array: exit 0 when nothing is missing
#
# TERRASEG_BIN: folder of the terraseg-* binaries (default: on PATH).
# Scratch goes to $TMPDIR (node-local disk on most clusters); a task killed
# by the scheduler leaves its scratch folder, the next run on the node removes it.
# (add --mem=... on clusters that require a memory request)
#SBATCH --job-name=terraseg-infer
#SBATCH --cpus-per-task=2
#SBATCH --requeue
set -euo pipefail
if [ $# -lt 2 ]; then
  echo "usage: sbatch --array=0-(N-1) $0 CATALOG(S) OUTPUT_DIR [terraseg-infer options]" >&2
  exit 2
fi
catalog=$1
out=$2
shift 2
bin=${TERRASEG_BIN:+$TERRASEG_BIN/}terraseg-infer
threads=${SLURM_CPUS_PER_TASK:-0}
# $catalog may be a glob: terraseg-infer expands it (quoted here on purpose).
exec "$bin" --input "$catalog" --output-dir "$out" --resume --tmp-dir "${TMPDIR:-/tmp}" \
  --set "threads=$threads" --quiet "$@"
