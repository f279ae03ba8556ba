#!/bin/bash
# The aggregate of one pietra stage after its job array: `pietra $STAGE` without --shard finds
# every unit done (or names the shards whose units are missing, exit 2) and writes the stage's
# tables, figures and index, byte-identical to a run that never sharded.
#SBATCH --job-name=pietra-aggregate
#SBATCH --cpus-per-task=2
#SBATCH --mem=16G
#SBATCH --time=01:00:00
#SBATCH --output=pietra-%x-%j.out
set -euo pipefail
: "${STAGE:?set STAGE to generate, learn or navigate}"
PIETRA="${PIETRA:-pietra}"
SCENARIO="${SCENARIO:-scenarios/paper.toml}"
OUT="${OUT:-results/paper}"
"$PIETRA" "$STAGE" --scenario "$SCENARIO" --out "$OUT" --threads "${SLURM_CPUS_PER_TASK:-1}"
if [ "$STAGE" = navigate ]; then
    "$PIETRA" report --scenario "$SCENARIO" --out "$OUT"
fi
