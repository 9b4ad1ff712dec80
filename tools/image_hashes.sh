#!/usr/bin/env bash
# Renders the built-in default scene ("builtin") and every scenes/*.toml at a small size with every majorant
# structure (and two-stage thinning), and prints one line per image: scene, variant, SHA-256 of
# the EXR. Refactors must not change a single bit of these images:
#
#   tools/image_hashes.sh > before.txt      # record
#   tools/image_hashes.sh --check FILE      # compare with a recording; exits 1 on any difference
#
# Run from the repository root after `cargo build --release`.
set -euo pipefail
cd "$(dirname "$0")/.."
kiri=target/release/kiri
[ -x "$kiri" ] || { echo "build first: cargo build --release" >&2; exit 2; }
out=target/image-hashes
mkdir -p "$out"

render_all() {
  local scenes=("builtin" scenes/*.toml)
  for scene in "${scenes[@]}"; do
    local name arg=()
    if [ "$scene" = builtin ]; then name=builtin; else name=$(basename "$scene" .toml); arg=("$scene"); fi
    # The cloud's and the fire's .vdb are generated (tools/make_cloud.py, make_fire.py), not shipped:
    # their scenes are skipped.
    case "$name" in cloud | cloud-sun | fire) continue ;; esac
    for variant in global grid-a grid-b grid-b-direct grid-a+two-stage grid-a@8+analog auto; do
      local flags=(--res 24x16 --spp 3 --seed 7 --quiet)
      case "$variant" in
        grid-a+two-stage) flags+=(--majorant grid-a --two-stage true) ;;
        grid-a@8+analog) flags+=(--majorant grid-a --majorant-res 8 --integrator analog) ;;
        *) flags+=(--majorant "$variant") ;;
      esac
      local exr="$out/$name-$variant.exr"
      "$kiri" render "${arg[@]}" "${flags[@]}" -o "$exr" > /dev/null 2>&1
      echo "$name $variant $(sha256sum "$exr" | cut -d' ' -f1)"
    done
  done
}

if [ "${1:-}" = "--check" ]; then
  [ -f "${2:-}" ] || { echo "usage: $0 --check RECORDED_FILE" >&2; exit 2; }
  now=$(render_all)
  if diff <(sort "$2") <(echo "$now" | sort); then
    echo "all $(echo "$now" | wc -l) images are bit-identical to $2"
  else
    echo "images differ from $2 (lines above: < recorded, > now)" >&2
    exit 1
  fi
else
  render_all
fi
