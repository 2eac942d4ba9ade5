#!/usr/bin/env bash
# One shard of a sharded lodplan bake, as a Slurm job-array task (task K bakes shard K of N).
# Usage: sbatch --array=1-N scripts/slurm/bake.sbatch SCENE PLAN OUT N [BAKE OPTIONS...]
#   PLAN: from `lodplan plan SCENE --shards N -o PLAN`; OUT: the bake directory all shards
#   share; a failed shard is rerun alone with --array=K. `scripts/slurm/submit` submits the
#   array and the dependent merge. $LODPLAN names the binary (default: lodplan on PATH).
#SBATCH --job-name=lodplan-bake
#SBATCH --cpus-per-task=1
set -euo pipefail
: "${SLURM_ARRAY_TASK_ID:?submit as a job array: sbatch --array=1-N bake.sbatch ...}"
scene=${1:?scene}; plan=${2:?plan}; out=${3:?out}; count=${4:?shard count}
shift 4
exec "${LODPLAN:-lodplan}" bake "$scene" --plan "$plan" --shard "$SLURM_ARRAY_TASK_ID/$count" \
  --out "$out" "$@"
