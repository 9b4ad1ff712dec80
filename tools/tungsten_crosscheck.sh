#!/usr/bin/env bash
# Cross-check Kiri against Tungsten on non-exponential media among surfaces (a Cornell box
# holding a homogeneous gas: exponential, Erlang k = 2 and Davis transmittances, and the four of
# Tungsten's non-exponential example). A tool, not CI:
# it needs a Tungsten build and about half an hour of rendering at the defaults on two cores.
#
#   tools/tungsten_crosscheck.sh TUNGSTEN [work-dir]
#
# TUNGSTEN is Tungsten's `tungsten` command-line renderer, or the folder of a Tungsten checkout
# (https://github.com/tunabrain/tungsten) in which it has been built; the variable
# TUNGSTEN_BIN may name it instead. This script does not build Tungsten: build it as its own
# Readme says (CMake; the `tungsten` target is the only one needed, no GUI or Qt). Kiri is built
# here (`cargo build --release`). Python needs numpy and OpenEXR (`pip install numpy OpenEXR`).
#
# XCHECK_RES (64), XCHECK_SPP (1024), XCHECK_THREADS (2) and XCHECK_CASES
# (exponential,erlang2,davis,linear,quadratic,double_exponential,pulse; also
# exponential_example; example: Tungsten's non-exponential example scene itself; voxel_erlang
# and voxel_davis: a heterogeneous voxel grid, which needs a Tungsten built with OpenVDB and
# Python's pyopenvdb, XCHECK_VDB_PYTHON naming a Python that has it) change the
# run, XCHECK_KIRI_RR=1 turns Kiri's Russian roulette on (for the speed comparison),
# XCHECK_VARIANTS (e.g. optical-depth) renders only those of Kiri's variants, and
# XCHECK_REUSE=1 compares the renders already in the work dir instead of rendering again; the
# scenes, the parameter mapping and the test are described in tools/tungsten_crosscheck.py.
# Exits non-zero if any case does not come out as expected (Kiri's `reciprocal` convention and
# its `optical-depth` framework pass; `entry`, `origin` and the exponential controls fail).
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
repo="$(dirname "$here")"

target="${1:-${TUNGSTEN_BIN:-}}"
work="${2:-tungsten-crosscheck}"
if [[ -z "$target" ]]; then
    awk 'NR > 1 && /^#/ { sub(/^# ?/, ""); print; next } NR > 1 { exit }' "${BASH_SOURCE[0]}"
    exit 2
fi
if [[ -d "$target" ]]; then
    found="$(find "$target" -type f -name tungsten -perm -u+x 2>/dev/null | head -n 1)"
    if [[ -z "$found" ]]; then
        echo "no built 'tungsten' executable under $target (build Tungsten first)" >&2
        exit 2
    fi
    target="$found"
fi
if [[ ! -x "$target" ]]; then
    echo "$target is not an executable" >&2
    exit 2
fi

python3 -c 'import numpy, OpenEXR' 2>/dev/null || {
    echo "python3 needs numpy and OpenEXR: pip install numpy OpenEXR" >&2
    exit 2
}

(cd "$repo" && cargo build --release --quiet)
kiri="${CARGO_TARGET_DIR:-$repo/target}/release/kiri"

echo "tungsten: $target"
start=$(date +%s)
status=0
python3 "$here/tungsten_crosscheck.py" "$kiri" "$target" "$work" || status=$?
echo "took $(( $(date +%s) - start )) s"
exit $status
