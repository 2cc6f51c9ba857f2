#!/bin/bash
# Joins the shards of simulate-array.sbatch into OUT/results.csv once every task has finished
# (queued by submit.sh with --dependency=afterok on the array).
#SBATCH --job-name=frictionmap-merge
#SBATCH --output=%x-%j.log
set -euo pipefail
: "${OUT:?set OUT to the output folder}"
FRICTIONMAP=${FRICTIONMAP:-frictionmap}
"$FRICTIONMAP" merge "$OUT/shards" --out "$OUT/results.csv"
