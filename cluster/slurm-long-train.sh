#!/usr/bin/env bash
# A long train's segmented pass as a Slurm array job: each array task runs
# one shard of the pass's groups of cars (those at places I, I+N, ... in
# the train's order, I the task's index, N the task count) on the cores
# Slurm gives it, storing each group's piece in a shared folder; a job
# after all of them merges the pieces into one recording, the same bytes as
# one process running the whole pass.
#
#   jid=$(sbatch --parsable --array=0-15 cluster/slurm-long-train.sh)
#   sbatch --dependency=afterok:$jid --export=ALL,WILDTWIN_MERGE=1 cluster/slurm-long-train.sh
#
# Arguments after the script are the pass's `simulate` flags, the same for
# every task and for the merge [default: the loaded unit coal train over
# the 12-crib site]. wildtwin reads SLURM_ARRAY_TASK_ID,
# SLURM_ARRAY_TASK_MIN and SLURM_ARRAY_TASK_COUNT itself, so `--shard` is
# not needed. A task that is preempted or fails can be run again as it is:
# it keeps the pieces it finished (`sbatch --array=7 ...`); the merge names
# any piece still missing and the shard that runs it.
#
#SBATCH --job-name=wildtwin-long-train
#SBATCH --cpus-per-task=2
#SBATCH --mem-per-cpu=1G
#SBATCH --time=04:00:00
#SBATCH --output=long-train/logs/%x-%A_%a.out
set -euo pipefail

WILDTWIN="${WILDTWIN:-wildtwin}"
PIECES="${WILDTWIN_PIECES:-long-train/pieces}"
RECORDING="${WILDTWIN_RECORDING:-long-train/pass.mcap}"
if [ "$#" -eq 0 ]; then
    set -- --site sites/cp-12-crib.toml --consist consists/unit-coal-130-loaded.toml
fi
mkdir -p "$PIECES" "$(dirname "$RECORDING")" long-train/logs

if [ "${WILDTWIN_MERGE:-0}" = 1 ]; then
    "$WILDTWIN" simulate "$@" --from-pieces "$PIECES" --out "$RECORDING" --progress never
else
    "$WILDTWIN" simulate "$@" --pieces "$PIECES" --threads "${SLURM_CPUS_PER_TASK:-1}" --progress never
fi
