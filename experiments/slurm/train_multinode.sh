#!/usr/bin/env bash
# Data-parallel training on several nodes: one terraseg-train process per
# task through srun; rank and world size come from SLURM_PROCID /
# SLURM_NTASKS (set by srun), the rendezvous from MASTER_ADDR / MASTER_PORT
# (exported here: the first node of the allocation), the gradients go
# through Gloo (LibTorch c10d). Rank 0 writes the checkpoints and logs.
#
#   sbatch --nodes=4 experiments/slurm/train_multinode.sh --config configs/train.yaml --output runs/city
#
# TERRASEG_BIN: folder of the terraseg-* binaries (default: on PATH).
# (add --mem=... on clusters that require a memory request)
#SBATCH --job-name=terraseg-train
#SBATCH --ntasks-per-node=1
#SBATCH --cpus-per-task=8
set -euo pipefail
if [ $# -lt 1 ]; then
  echo "usage: sbatch --nodes=N $0 [terraseg-train options]" >&2
  exit 2
fi
bin=${TERRASEG_BIN:+$TERRASEG_BIN/}terraseg-train
MASTER_ADDR=$(scontrol show hostnames "$SLURM_JOB_NODELIST" | head -n 1)
MASTER_PORT=${MASTER_PORT:-$((29500 + SLURM_JOB_ID % 1000))}
export MASTER_ADDR MASTER_PORT
# srun starts SLURM_NTASKS copies; each reads SLURM_PROCID as its rank.
exec srun --kill-on-bad-exit=1 "$bin" --set "threads=${SLURM_CPUS_PER_TASK:-0}" "$@"
