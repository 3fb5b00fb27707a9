#!/bin/bash
# SPDX-License-Identifier: MIT
# A parameter study spread over a Slurm job array: one shard per array task,
# then `omnisim merge` joins them (docs/sweep.md). Submit from the source tree:
#     mkdir -p out/pid-study && sbatch docs/examples/sweep.slurm
# and when every task has finished:
#     omnisim merge out/pid-study --objective settling_time_vx
# The array counts from 1: --shard K/N takes K = 1..N. A task that is re-run
# (after a time limit, a node failure) resumes from its journal.
#SBATCH --job-name=omnisim-sweep
#SBATCH --array=1-8
#SBATCH --cpus-per-task=4
#SBATCH --time=00:30:00
#SBATCH --output=out/pid-study/slurm-%A_%a.log
set -euo pipefail

omnisim sweep scenarios/paper_fig5.ini \
    --vary controller.kp=0.02:0.5:25 \
    --vary controller.ki=0:60:25 \
    --vary friction.mu_max=0.2,0.3 \
    -j "${SLURM_CPUS_PER_TASK:-1}" \
    --shard "${SLURM_ARRAY_TASK_ID}/${SLURM_ARRAY_TASK_COUNT}" \
    -o out/pid-study
