#!/usr/bin/env bash
# How much of the speed-up over the global majorant is set by the memory hierarchy: the default
# scene (E = 10, K = 10) with its octave-noise grid generated at 32³ (128 KiB, in L2), 64³, 128³
# (the default, 8 MiB) and 256³ (64 MiB), each measured with `kiri experiment` (global against
# auto, interleaved equal-time slices in one process). Prints one summary row per method and
# resolution; the runs are kept under target/memory-sweep/.
#
#   cargo build --release && tools/memory_sweep.sh
set -euo pipefail
cd "$(dirname "$0")/.."
kiri=target/release/kiri
[ -x "$kiri" ] || { echo "build first: cargo build --release" >&2; exit 2; }
out=target/memory-sweep
mkdir -p "$out"
for res in 32 64 128 256; do
  sed "s/^res = 128$/res = $res/" scenes/default.toml > "$out/scene-$res.toml"
  grep -q "^res = $res$" "$out/scene-$res.toml" || { echo "scenes/default.toml has no 'res = 128' line" >&2; exit 1; }
  cat > "$out/sweep-$res.toml" <<TOML
name = "memory-sweep-$res"
description = "The default scene with its noise grid at ${res}³: global against auto."
scene = "scene-$res.toml"

[run]
width = 96
height = 96
methods = ["global", "auto"]
E = [10.0]
K = [10.0]
slices = 6
passes_per_slice = 1
min_slice_seconds = 0.25
repeats = 3
plots = []
TOML
  "$kiri" experiment "$out/sweep-$res.toml" --out "$out/run-$res" > /dev/null
  grep -E "^\| 10 \| 10 \|" "$out/run-$res/summary.md" | sed "s/^/${res}³ /"
done
