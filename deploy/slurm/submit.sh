#!/usr/bin/env bash
# Submits a Kiri render as a Slurm job array plus a dependent merge job, and prints both job ids.
#
#   deploy/slurm/submit.sh [-n TASKS] [-c CPUS_PER_TASK] [-w WORK_DIR] [-p PARTITION] [-t TIME]
#                          SCENE TOTAL_SPP OUT.exr [-- extra kiri render flags...]
#
# TASKS array tasks (default 4) each render TOTAL_SPP/TASKS passes into WORK_DIR/parts (default
# WORK_DIR: OUT.exr's folder + /kiri-<scene name>; it must be on storage shared by the nodes);
# the merge job waits for all of them (afterok) and writes OUT.exr and OUT.png. Job logs go to
# WORK_DIR/logs. The kiri binary is $KIRI (default: `kiri` on PATH), resolved here to an
# absolute path so the jobs use the same one. Output, one line each:
#   array JOBID
#   merge JOBID
set -euo pipefail

usage() {
  sed -n '4,6p' "$0" | sed 's/^# \{0,1\}//' >&2
  exit 2
}

tasks=4 cpus=1 work="" partition="" time_limit=""
while getopts "n:c:w:p:t:h" opt; do
  case $opt in
    n) tasks=$OPTARG ;;
    c) cpus=$OPTARG ;;
    w) work=$OPTARG ;;
    p) partition=$OPTARG ;;
    t) time_limit=$OPTARG ;;
    *) usage ;;
  esac
done
shift $((OPTIND - 1))
[ "$#" -ge 3 ] || usage
scene=$1 total_spp=$2 out=$3
shift 3
[ "${1:-}" = "--" ] && shift

for v in "$tasks" "$cpus" "$total_spp"; do
  case $v in '' | *[!0-9]* | 0) echo "TASKS, CPUS_PER_TASK and TOTAL_SPP must be positive integers (got '$v')" >&2; exit 2 ;; esac
done
if [ "$tasks" -gt "$total_spp" ]; then
  echo "$tasks tasks for $total_spp passes: use at most one task per pass" >&2
  exit 2
fi
[ -f "$scene" ] || { echo "scene file $scene not found" >&2; exit 2; }

here=$(cd "$(dirname "$0")" && pwd)
kiri=$(command -v "${KIRI:-kiri}") || { echo "kiri binary '${KIRI:-kiri}' not found (set KIRI=/path/to/kiri)" >&2; exit 2; }
abs() { (cd "$(dirname "$1")" && printf '%s/%s\n' "$(pwd)" "$(basename "$1")"); }
scene=$(abs "$scene")
mkdir -p "$(dirname "$out")"
out=$(abs "$out")
if [ -z "$work" ]; then
  name=$(basename "$scene"); name=${name%.*}
  work="$(dirname "$out")/kiri-$name"
fi
mkdir -p "$work/parts" "$work/logs"
work=$(cd "$work" && pwd)
if compgen -G "$work/parts/part-*.kfilm" > /dev/null || compgen -G "$work/parts/checkpoints/*.kfilm" > /dev/null; then
  echo "$work/parts already holds parts or checkpoints of an earlier run: remove them or choose another -w" >&2
  exit 2
fi

common=(--parsable --export=ALL,KIRI="$kiri")
[ -n "$partition" ] && common+=(--partition="$partition")
[ -n "$time_limit" ] && common+=(--time="$time_limit")

array_id=$(sbatch "${common[@]}" --array="0-$((tasks - 1))" --cpus-per-task="$cpus" \
  --output="$work/logs/render-%A_%a.log" \
  "$here/render-array.sbatch" "$scene" "$total_spp" "$work/parts" "$@")
array_id=${array_id%%;*}
merge_id=$(sbatch "${common[@]}" --dependency="afterok:$array_id" --kill-on-invalid-dep=yes \
  --output="$work/logs/merge-%j.log" \
  "$here/merge.sbatch" "$work/parts" "$tasks" "$out")
merge_id=${merge_id%%;*}
echo "array $array_id"
echo "merge $merge_id"
