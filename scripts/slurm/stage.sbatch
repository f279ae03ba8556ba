#!/bin/bash
# One SLURM job-array task of one pietra stage: `pietra $STAGE --shard slurm` (K from
# SLURM_ARRAY_TASK_ID counted from SLURM_ARRAY_TASK_MIN, N = SLURM_ARRAY_TASK_COUNT), writing its
# units into the shared run folder $OUT. Submitted by submit-paper.sh; runnable by hand:
#   STAGE=learn sbatch --array=1-60 scripts/slurm/stage.sbatch
#SBATCH --job-name=pietra-shard
#SBATCH --cpus-per-task=2
#SBATCH --mem=8G
#SBATCH --time=04:00:00
#SBATCH --output=pietra-%x-%A_%a.out
set -euo pipefail
: "${STAGE:?set STAGE to generate, learn or navigate}"
PIETRA="${PIETRA:-pietra}"
SCENARIO="${SCENARIO:-scenarios/paper.toml}"
OUT="${OUT:-results/paper}"
# One task is single-threaded per unit; rayon spreads the shard's units over its CPUs.
exec "$PIETRA" "$STAGE" --scenario "$SCENARIO" --out "$OUT" --shard slurm \
    --threads "${SLURM_CPUS_PER_TASK:-1}"
