#!/usr/bin/env bash
# CI test of the Slurm recipe in deploy/slurm/: starts a throwaway single-node Slurm cluster on
# this machine (munged, slurmctld, slurmd; all state in a temporary folder, all traffic on
# 127.0.0.1, ports 16817/16818), submits the CI scene as a 4-task job array plus the dependent
# merge job through deploy/slurm/submit.sh, waits for both (bounded), and checks that the merged
# EXR equals a single-process `kiri render --spp 8` bit for bit. Every daemon it started is
# stopped on exit, success or not; on failure the daemons' and jobs' logs are printed.
#
# Runs as root (it installs Debian packages and runs the daemons as root):
#   tools/ci_slurm.sh            # uses target/release/kiri, building it if needed
#   KIRI=/path/to/kiri tools/ci_slurm.sh
set -euo pipefail
cd "$(dirname "$0")/.."
repo=$(pwd)

timeout_s=${KIRI_SLURM_TIMEOUT:-300}
tasks=4 spp=8
scene="$repo/deploy/slurm/ci/scene.toml"

[ "$(id -u)" -eq 0 ] || { echo "ci_slurm.sh must run as root (it starts munged, slurmctld, slurmd)"; exit 1; }

echo "== slurm: packages"
if ! command -v slurmctld > /dev/null || ! command -v slurmd > /dev/null || ! command -v sbatch > /dev/null \
  || ! command -v munged > /dev/null; then
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  # Debian 12 splits slurm-wlm into the controller, the node daemon and the client commands.
  apt-get install -y -qq --no-install-recommends slurmctld slurmd slurm-client munge > /dev/null
fi
slurmctld -V

if [ -n "${KIRI:-}" ]; then
  kiri=$(command -v "$KIRI")
else
  cargo build --release --locked --quiet --bin kiri
  kiri="$repo/target/release/kiri"
fi
echo "kiri: $kiri"

dir=$(mktemp -d /tmp/kiri-slurm.XXXXXX)
chmod 755 "$dir" # munged wants its socket path traversable
mkdir -p "$dir/munge" "$dir/state" "$dir/spool" "$dir/log" "$dir/out"
chmod 755 "$dir/munge"
pids=()
jobs_submitted=""
ok=0

print_logs() {
  for f in "$dir"/log/* "$dir"/out/kiri-*/logs/*.log; do
    [ -f "$f" ] || continue
    echo "---- $f"
    tail -n 60 "$f"
  done
}

cleanup() {
  local status=$?
  set +e
  if [ -n "$jobs_submitted" ]; then scancel $jobs_submitted 2> /dev/null; sleep 1; fi
  # Stop in reverse order of starting: slurmd, slurmctld, munged; each by the pid we recorded.
  for ((i = ${#pids[@]} - 1; i >= 0; i--)); do
    kill "${pids[i]}" 2> /dev/null
    for _ in $(seq 50); do kill -0 "${pids[i]}" 2> /dev/null || break; sleep 0.1; done
    kill -9 "${pids[i]}" 2> /dev/null
    wait "${pids[i]}" 2> /dev/null
  done
  if [ "$ok" -eq 1 ]; then
    rm -rf "$dir"
  else
    echo "slurm CI test FAILED (status $status); logs:"
    print_logs
    echo "state kept in $dir"
  fi
  exit "$status"
}
trap cleanup EXIT

fail() { echo "slurm CI test: $*"; exit 1; }

echo "== slurm: daemons (state in $dir)"
# A fresh key for this cluster only; munged refuses keys readable by others.
head -c 1024 /dev/urandom > "$dir/munge/munge.key"
chmod 400 "$dir/munge/munge.key"
munged --foreground --force --key-file="$dir/munge/munge.key" --socket="$dir/munge/munge.socket" \
  --pid-file="$dir/munge/munged.pid" --log-file="$dir/log/munged.log" --seed-file="$dir/munge/munged.seed" 2> "$dir/log/munged.stderr" &
pids+=($!)
for _ in $(seq 50); do [ -S "$dir/munge/munge.socket" ] && break; sleep 0.1; done
[ -S "$dir/munge/munge.socket" ] || fail "munged did not create its socket"
munge --socket="$dir/munge/munge.socket" -n | unmunge --socket="$dir/munge/munge.socket" > /dev/null \
  || fail "munge round trip failed"

node=$(hostname -s)
sed -e "s|@NODE@|$node|g" -e "s|@CPUS@|$(nproc)|g" -e "s|@DIR@|$dir|g" \
  "$repo/deploy/slurm/ci/slurm.conf" > "$dir/slurm.conf"
export SLURM_CONF="$dir/slurm.conf"
slurmctld -D -i -f "$SLURM_CONF" > "$dir/log/slurmctld.stderr" 2>&1 &
pids+=($!)
slurmd -D -f "$SLURM_CONF" > "$dir/log/slurmd.stderr" 2>&1 &
pids+=($!)

state=""
for _ in $(seq 60); do
  state=$(sinfo -h -N -n "$node" -o %t 2> /dev/null || true)
  [ "$state" = "idle" ] && break
  sleep 1
done
[ "$state" = "idle" ] || fail "node $node is not idle after 60 s (state '$state')"
sinfo

echo "== slurm: submit $tasks array tasks x $((spp / tasks)) passes + merge"
ids=$(KIRI="$kiri" "$repo/deploy/slurm/submit.sh" -n "$tasks" -w "$dir/out/kiri-ci" "$scene" "$spp" "$dir/out/merged.exr")
echo "$ids"
array_id=$(awk '$1 == "array" { print $2 }' <<< "$ids")
merge_id=$(awk '$1 == "merge" { print $2 }' <<< "$ids")
[ -n "$array_id" ] && [ -n "$merge_id" ] || fail "submit.sh did not print the job ids"
jobs_submitted="$array_id $merge_id"

start=$SECONDS
while [ -n "$(squeue -h -j "$array_id,$merge_id" -o %i 2> /dev/null)" ]; do
  [ $((SECONDS - start)) -lt "$timeout_s" ] || { squeue; fail "jobs not finished after $timeout_s s"; }
  sleep 1
done
echo "jobs finished in $((SECONDS - start)) s"
# Without accounting the controller remembers finished jobs for MinJobAge (300 s by default).
for id in "$array_id" "$merge_id"; do
  states=$(scontrol -o show job "$id" | grep -o 'JobState=[A-Z_]*' | sort | uniq -c)
  echo "job $id: $(tr '\n' ' ' <<< "$states")"
  if grep -v -q 'JobState=COMPLETED' <<< "$states"; then fail "job $id did not complete"; fi
done
[ "$(scontrol -o show job "$array_id" | wc -l)" -eq "$tasks" ] || fail "the array did not have $tasks tasks"

echo "== slurm: merged image against one process"
[ -s "$dir/out/merged.exr" ] && [ -s "$dir/out/merged.png" ] || fail "the merge job wrote no EXR/PNG"
"$kiri" render "$scene" --spp "$spp" --quiet -o "$dir/out/single.exr" > /dev/null
cmp "$dir/out/merged.exr" "$dir/out/single.exr" || fail "merged EXR differs from the single-process render"
echo "slurm: $tasks-task array + merge equals kiri render --spp $spp bit for bit"
ok=1
