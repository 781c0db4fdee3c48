#!/usr/bin/env bash
# A wildtwin sweep as a Slurm array job: each array task runs one shard of
# the sweep's runs (the runs whose index is the task's, modulo the task
# count), on all the cores Slurm gives it, into its own folder; a last job,
# after all of them, merges the shards and checks that every run is there
# exactly once.
#
#   sbatch --array=0-15 cluster/slurm-sweep.sh sweeps/flats-example.toml
#   # when it has run (or chain it: see the merge line below):
#   wildtwin sweep merge sweep-results/shards/shard-* --out sweep-results/merged
#
# wildtwin reads SLURM_ARRAY_TASK_ID, SLURM_ARRAY_TASK_MIN and
# SLURM_ARRAY_TASK_COUNT itself, so `--shard` is not needed. A task that is
# preempted or fails can be run again as it is: it skips the runs it has
# done (`sbatch --array=7 ...`).
#
#SBATCH --job-name=wildtwin-sweep
#SBATCH --cpus-per-task=8
#SBATCH --mem-per-cpu=1G
#SBATCH --time=02:00:00
#SBATCH --output=sweep-results/logs/%x-%A_%a.out
set -euo pipefail

SPEC="${1:?give the sweep file: sbatch --array=0-N cluster/slurm-sweep.sh SPEC}"
OUT="${WILDTWIN_SWEEP_OUT:-sweep-results/shards}"
WILDTWIN="${WILDTWIN:-wildtwin}"
mkdir -p "$OUT" sweep-results/logs

"$WILDTWIN" sweep run "$SPEC" \
    --out "$OUT/shard-${SLURM_ARRAY_TASK_ID}" \
    --threads "${SLURM_CPUS_PER_TASK:-0}" \
    --progress never

# To merge automatically once every task has ended, submit the merge as a
# dependent job, e.g.:
#   jid=$(sbatch --parsable --array=0-15 cluster/slurm-sweep.sh SPEC)
#   sbatch --dependency=afterok:$jid --wrap "wildtwin sweep merge sweep-results/shards/shard-* --out sweep-results/merged"
