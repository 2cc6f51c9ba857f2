#!/bin/bash
# One shard of a frictionmap run per array task. Submit with submit.sh (which also queues the
# merge), or by hand:
#   sbatch --array=0-3 --export=ALL,SCENARIO=scenarios/map_mu_b.toml,OUT=run simulate-array.sbatch
# Each task reads its shard from SLURM_ARRAY_TASK_ID and the array's size (--shard auto), and
# writes OUT/shards/part-<task>.csv with its metadata beside it.
#SBATCH --job-name=frictionmap-shard
#SBATCH --output=%x-%A_%a.log
#SBATCH --cpus-per-task=1
set -euo pipefail
: "${SCENARIO:?set SCENARIO to the scenario file}"
: "${OUT:?set OUT to the output folder}"
FRICTIONMAP=${FRICTIONMAP:-frictionmap}
BACKEND=${BACKEND:-auto}
mkdir -p "$OUT/shards"
"$FRICTIONMAP" simulate "$SCENARIO" --backend "$BACKEND" --shard auto \
    --out "$OUT/shards/part-${SLURM_ARRAY_TASK_ID}.csv"
