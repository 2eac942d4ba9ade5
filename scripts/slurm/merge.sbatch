#!/usr/bin/env bash
# The merge of a sharded lodplan bake, submitted by scripts/slurm/submit to run after every
# shard of the array succeeded. Usage: sbatch --dependency=afterok:ARRAY merge.sbatch OUT
#SBATCH --job-name=lodplan-merge
#SBATCH --cpus-per-task=1
set -euo pipefail
exec "${LODPLAN:-lodplan}" merge "${1:?bake directory}"
