#!/bin/bash
# Submits a sharded simulate run as a Slurm job array and its merge as a dependent job.
#   examples/slurm/submit.sh SCENARIO OUT_DIR [TASKS]
# The merge runs only if every array task succeeded (afterok). Prints both job ids.
set -euo pipefail
SCENARIO=$(realpath "$1")
OUT=$(realpath -m "$2")
TASKS=${3:-4}
HERE=$(dirname "$(realpath "$0")")
mkdir -p "$OUT"
export SCENARIO OUT
array=$(sbatch --parsable --chdir="$OUT" --array=0-$((TASKS - 1)) --export=ALL "$HERE/simulate-array.sbatch")
merge=$(sbatch --parsable --chdir="$OUT" --dependency=afterok:"$array" --export=ALL "$HERE/merge.sbatch")
echo "array job $array ($TASKS tasks), merge job $merge: $OUT/results.csv when done"
