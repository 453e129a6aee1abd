#!/usr/bin/env bash
# `autopilot sweep` on Slurm: a job array of N shards, then a merge job that runs once every
# shard has succeeded (afterok). On the login node, from the repository (or any directory the
# compute nodes share):
#
#   scripts/cluster/sweep.sbatch SPEC.toml OUT N        # submits the array and the merge
#
# which is the same as
#
#   jid=$(sbatch --parsable --array=0-$((N-1)) scripts/cluster/sweep.sbatch SPEC.toml OUT)
#   sbatch --dependency=afterok:$jid --export=ALL,SWEEP_MERGE=N scripts/cluster/sweep.sbatch SPEC.toml OUT
#
# Array task K runs `autopilot sweep SPEC --shard K/N --out OUT/shard-K` (K is
# SLURM_ARRAY_TASK_ID, N SLURM_ARRAY_TASK_COUNT: the array must be 0-(N-1)) with one worker
# thread per CPU of the task; the merge writes OUT/merged (runs.jsonl, aggregate.md, figures/).
# OUT must be on a file system every node sees, and fresh for each sweep. AUTOPILOT names the
# binary (default: target/release/autopilot, else `autopilot` on PATH); build it first with
# `cargo build --release`.
#
#SBATCH --job-name=autopilot-sweep
#SBATCH --cpus-per-task=4
#SBATCH --time=04:00:00
#SBATCH --output=%x-%A_%a.out
set -euo pipefail

spec=${1:?usage: sweep.sbatch SPEC.toml OUT [N]}
out=${2:?usage: sweep.sbatch SPEC.toml OUT [N]}
if [[ -z ${AUTOPILOT:-} ]]; then
    if [[ -x target/release/autopilot ]]; then AUTOPILOT=target/release/autopilot; else AUTOPILOT=autopilot; fi
fi

if [[ -n ${SLURM_ARRAY_TASK_ID:-} ]]; then
    k=$SLURM_ARRAY_TASK_ID
    n=${SLURM_ARRAY_TASK_COUNT:?SLURM_ARRAY_TASK_COUNT is not set (Slurm 18.08 or newer sets it)}
    exec "$AUTOPILOT" sweep "$spec" --shard "$k/$n" --out "$out/shard-$k" --jobs "${SLURM_CPUS_PER_TASK:-1}" --quiet
elif [[ -n ${SWEEP_MERGE:-} ]]; then
    dirs=()
    for ((k = 0; k < SWEEP_MERGE; k++)); do dirs+=("$out/shard-$k"); done
    exec "$AUTOPILOT" sweep merge "${dirs[@]}" --out "$out/merged"
else
    n=${3:?usage: sweep.sbatch SPEC.toml OUT N (N: the number of shards)}
    [[ $n =~ ^[1-9][0-9]*$ ]] || { echo "sweep.sbatch: N must be a positive integer, got $n" >&2; exit 2; }
    "$AUTOPILOT" sweep --help >/dev/null  # fail here, not in N tasks, when the binary is missing
    array=$(sbatch --parsable --array="0-$((n - 1))" "$0" "$spec" "$out")
    merge=$(sbatch --parsable --dependency="afterok:${array%%;*}" --export="ALL,SWEEP_MERGE=$n" \
        --job-name=autopilot-sweep-merge --cpus-per-task=1 "$0" "$spec" "$out")
    echo "submitted shards as job array ${array%%;*} (0-$((n - 1))), the merge as job ${merge%%;*}: results in $out/merged"
fi
