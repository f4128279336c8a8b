#!/usr/bin/env bash
# The main job on the embedded sample: set up, build, convert samples/demo.nii.gz
# (64x64x48, a knot and two vessels) into an .octv file, describe it, and render it.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/setup.sh"
out="$root/build/demo"
mkdir -p "$out"
"$root/build/bin/octbuild" "$root/samples/demo.nii.gz" -o "$out/demo.octv" --force \
  --range tube=40:255 --range all=1:255
"$root/build/bin/octrender" info "$out/demo.octv"
"$root/build/bin/octrender" render "$out/demo.octv" -o "$out/demo.png" --force --preset surface \
  --size 512x512 --azimuth 30 --elevation 25 --stats
"$root/build/bin/octrender" render "$out/demo.octv" -o "$out/demo_tm.png" --force --preset surface \
  --size 512x512 --azimuth 30 --elevation 25 --method tm --stats
echo "demo: wrote $out/demo.octv and the images $out/demo.png (raycasting) and $out/demo_tm.png (texture mapping)"
