#!/bin/bash
# The paper protocol on a SLURM cluster: generate -> learn -> navigate, each a job array of
# shards followed by its aggregate job, chained with --dependency=afterok. The run folder $OUT
# must be on a file system every node sees (NFS, Lustre, ...), and `pietra` built on each node's
# architecture (cargo build --release; results are the same bytes on any x86-64 with FMA).
#
#   PIETRA=$PWD/target/release/pietra OUT=/shared/pietra/paper scripts/slurm/submit-paper.sh
#
# Array sizes (units per stage of scenarios/paper.toml): 30 maps, 1,140 trainings, 50 CVaR-map
# sets (5 map sources x 10 test maps, each with its 36 trials). More tasks than units is harmless
# (a task with no units does nothing); fewer gives each task several. Override with
# GENERATE_TASKS, LEARN_TASKS, NAVIGATE_TASKS; extra sbatch options (partition, account) in
# SBATCH_OPTS.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
export PIETRA="${PIETRA:-pietra}" SCENARIO="${SCENARIO:-scenarios/paper.toml}" OUT="${OUT:-results/paper}"
opts=(${SBATCH_OPTS:-})
dep=()
for stage in generate learn navigate; do
    case $stage in
        generate) n="${GENERATE_TASKS:-30}" ;;
        learn) n="${LEARN_TASKS:-60}" ;;
        navigate) n="${NAVIGATE_TASKS:-50}" ;;
    esac
    arr=$(sbatch --parsable "${opts[@]}" "${dep[@]}" --array=1-"$n" \
        --export=ALL,STAGE=$stage --job-name="pietra-$stage" "$here/stage.sbatch")
    agg=$(sbatch --parsable "${opts[@]}" --dependency=afterok:"$arr" \
        --export=ALL,STAGE=$stage --job-name="pietra-$stage-aggregate" "$here/aggregate.sbatch")
    echo "$stage: array $arr (1-$n), aggregate $agg"
    dep=(--dependency=afterok:"$agg")
done
