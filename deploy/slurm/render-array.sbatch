#!/usr/bin/env bash
# One task of a Kiri job array: renders its share of the passes of a scene into a partial film.
#
# Usage (submit.sh does this for you):
#   sbatch --array=0-$((N-1)) render-array.sbatch SCENE TOTAL_SPP PARTS_DIR [extra kiri render flags...]
#
# Task i of N renders passes [floor(i*S/N), floor((i+1)*S/N)) of the S = TOTAL_SPP passes (one
# sample per pixel each), so the N ranges tile 0..S exactly, differ in length by at most one,
# and `kiri merge` of the N parts equals `kiri render --spp S` bit for bit. PARTS_DIR must be on
# storage every node and the merge job can see. The kiri binary is $KIRI (default: `kiri` on
# PATH). Extra flags (e.g. --seed, --res) go to every task unchanged: they must be the same for
# all parts, which `kiri merge` checks.
#
# Each task checkpoints its film to PARTS_DIR/checkpoints/part-NNNNN.kfilm (every 60 s, and
# when stopped by SIGTERM, as Slurm sends at preemption or the time limit) and runs with
# --resume-or-start, so a task that is requeued or resubmitted resumes where its last
# checkpoint left off and a task that never checkpointed starts afresh — the same command
# either way, and the same part bit for bit.
#SBATCH --job-name=kiri-render
#SBATCH --cpus-per-task=1
set -euo pipefail

if [ "$#" -lt 3 ]; then
  echo "usage: sbatch --array=0-(N-1) $0 SCENE TOTAL_SPP PARTS_DIR [kiri render flags...]" >&2
  exit 2
fi
scene=$1 total_spp=$2 parts_dir=$3
shift 3
kiri=${KIRI:-kiri}

: "${SLURM_ARRAY_TASK_ID:?not running as a Slurm array task (submit with sbatch --array)}"
: "${SLURM_ARRAY_TASK_COUNT:?}" "${SLURM_ARRAY_TASK_MIN:?}" "${SLURM_ARRAY_TASK_MAX:?}"
count=$SLURM_ARRAY_TASK_COUNT
index=$((SLURM_ARRAY_TASK_ID - SLURM_ARRAY_TASK_MIN))
# The pass arithmetic needs the tasks to be numbered MIN, MIN+1, ..., MIN+COUNT-1 (no step, no
# gaps): otherwise two tasks would share a range or a range would be lost.
if [ $((SLURM_ARRAY_TASK_MAX - SLURM_ARRAY_TASK_MIN + 1)) -ne "$count" ]; then
  echo "array ${SLURM_ARRAY_TASK_MIN}-${SLURM_ARRAY_TASK_MAX} has $count tasks: submit a contiguous range (--array=0-$((count - 1)))" >&2
  exit 2
fi
case $total_spp in '' | *[!0-9]*) echo "TOTAL_SPP must be a positive integer, not '$total_spp'" >&2; exit 2 ;; esac
if [ "$total_spp" -lt "$count" ]; then
  echo "$count tasks for $total_spp passes: some tasks would have nothing to render" >&2
  exit 2
fi

first=$((index * total_spp / count))
end=$(((index + 1) * total_spp / count))
part=$(printf '%s/part-%05d.kfilm' "$parts_dir" "$index")
checkpoint=$(printf '%s/checkpoints/part-%05d.kfilm' "$parts_dir" "$index")
threads=${SLURM_CPUS_PER_TASK:-1}

echo "task $index of $count: passes $first..$end of $total_spp -> $part ($threads threads, $(hostname -s))"
mkdir -p "$parts_dir/checkpoints"
"$kiri" render "$scene" --passes "$first..$end" --partial "$part" --threads "$threads" --quiet \
  --checkpoint "$checkpoint" --resume-or-start "$@"
