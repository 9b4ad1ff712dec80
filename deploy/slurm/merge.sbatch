#!/usr/bin/env bash
# The merge job of a Kiri job array: runs after every array task succeeded
# (--dependency=afterok:<array job id>) and merges their partial films into one image.
#
# Usage (submit.sh does this for you):
#   sbatch --dependency=afterok:JOBID merge.sbatch PARTS_DIR TASKS OUT.exr
#
# Refuses to merge unless exactly TASKS parts are present (a lost part would otherwise only show
# as a gap); `kiri merge` itself checks that the parts belong to one scene and settings and
# tile the passes without overlap. Writes OUT.exr and the PNG beside it (OUT.png).
#SBATCH --job-name=kiri-merge
#SBATCH --cpus-per-task=1
set -euo pipefail

if [ "$#" -ne 3 ]; then
  echo "usage: sbatch --dependency=afterok:JOBID $0 PARTS_DIR TASKS OUT.exr" >&2
  exit 2
fi
parts_dir=$1 tasks=$2 out=$3
kiri=${KIRI:-kiri}

shopt -s nullglob
parts=("$parts_dir"/part-*.kfilm)
if [ "${#parts[@]}" -ne "$tasks" ]; then
  echo "expected $tasks parts in $parts_dir, found ${#parts[@]}" >&2
  exit 1
fi
"$kiri" merge "${parts[@]}" -o "$out" --png "${out%.*}.png"
echo "merged ${#parts[@]} parts into $out"
