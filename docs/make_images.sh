#!/bin/bash
# Renders the README's pictures of the world, real units and label maps into
# docs/images/ from the mricron-data templates (installed by scripts/setup.sh) and
# docs/ct_phantom.py. Run from the repository root after a build:
#   bash docs/make_images.sh [build]
set -euo pipefail
build=${1:-build}
bin=$build/bin
out=docs/images
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
t=/usr/share/mricron/templates
mkdir -p "$out"
view=(--size 320x320 --azimuth 0 --elevation 0 -q -f)
turned=(--size 320x320 --azimuth 40 --elevation 10 -q -f)

"$bin/octbuild" "$t/ch2.nii.gz" -o "$work/ch2.octv" -q
"$bin/octrender" render "$work/ch2.octv" -o "$out/ch2_front.png" "${view[@]}"
# ch2 stored LAS (x running to the subject's left, as FSL's MNI152 is): the world camera
# still faces the subject; in index space the face is mirrored
/usr/bin/python3 - "$t/ch2.nii.gz" "$work/ch2_las.nii.gz" <<'PY'
import sys
import nibabel as nib
img = nib.load(sys.argv[1])
from_ras = nib.orientations.ornt_transform(nib.orientations.io_orientation(img.affine),
                                           nib.orientations.axcodes2ornt("LAS"))
nib.save(img.as_reoriented(from_ras), sys.argv[2])
PY
"$bin/octbuild" "$work/ch2_las.nii.gz" -o "$work/las.octv" -q
"$bin/octrender" render "$work/las.octv" -o "$out/las_turned.png" "${turned[@]}"
"$bin/octrender" render "$work/las.octv" -o "$out/las_turned_index_space.png" "${turned[@]}" \
  --index-space
"$bin/octbuild" "$t/aal.nii.gz" -o "$work/aal.octv" -q
"$bin/octrender" render "$work/aal.octv" -o "$out/aal.png" --lut "$t/aal.nii.lut" \
  --size 320x320 --azimuth 30 --elevation 20 -q -f
/usr/bin/python3 docs/ct_phantom.py "$work/ct.nii.gz"
"$bin/octbuild" "$work/ct.nii.gz" -o "$work/ct.octv" -q
"$bin/octrender" render "$work/ct.octv" -o "$out/ct_bone_window.png" --preset bone \
  --window 400,1800 --size 320x320 --azimuth 20 --elevation 10 -q -f
"$bin/octrender" render "$work/ch2.octv" -o "$out/ch2_clipped.png" --clip 1,0,0,0 \
  --size 320x320 --azimuth -60 --elevation 15 -q -f
# the same view in parallel and in perspective (70 degrees: the near side of the
# head grows, the far side shrinks)
close=(--size 320x320 --azimuth 35 --elevation 15 --zoom 0.9 -q -f)
"$bin/octrender" render "$work/ch2.octv" -o "$out/ch2_parallel.png" "${close[@]}"
"$bin/octrender" render "$work/ch2.octv" -o "$out/ch2_perspective.png" "${close[@]}" \
  --perspective 70
ls -l "$out"
