#!/bin/sh
# scripts/slurm_sweep.sh: a SLURM job array running one shard of
# scripts/sweep_example.lua per task (see flapdyn(1), EXAMPLES).
#
#   sbatch --array=1-16 scripts/slurm_sweep.sh n=200 trials=50
#   flapdyn merge -o results/sweep.csv results/sweep.shard-*-of-16.csv
#
# Arguments are passed to the script (parameters such as n=200).  Without
# SLURM, set SLURM_ARRAY_TASK_ID and SLURM_ARRAY_TASK_COUNT by hand to try it.
#SBATCH --job-name=flapdyn-sweep
#SBATCH --array=1-16
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=1
#SBATCH --time=00:30:00
#SBATCH --output=flapdyn-sweep-%A_%a.log
set -eu
: "${SLURM_ARRAY_TASK_ID:?run under sbatch --array=1-N, or set SLURM_ARRAY_TASK_ID}"
count=${SLURM_ARRAY_TASK_COUNT:-16}
# sbatch runs a copy of this file, so find the sweep from the submit directory
script=${FLAPDYN_SCRIPT:-${SLURM_SUBMIT_DIR:-.}/scripts/sweep_example.lua}
flapdyn "$script" --csv -o results -q --shard "$SLURM_ARRAY_TASK_ID/$count" "$@"
