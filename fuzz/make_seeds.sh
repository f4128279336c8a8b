#!/usr/bin/env bash
# Makes the seed corpora of the fuzz targets from real files, into OUT/<target>/.
# Usage: fuzz/make_seeds.sh BIN_DIR OUT   (BIN_DIR holds octbuild and octsample)
# Generated, never committed; the small hand-made seeds in fuzz/seeds/ come beside them.
set -euo pipefail
bin="$1"
out="$2"
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
brainsmall=/usr/share/doc/libvolpack1-dev/examples/brainsmall.den
work="$out/.work"
rm -rf "$out"
mkdir -p "$work"
for t in fuzz_octv_open fuzz_block_extract fuzz_render fuzz_raw_import fuzz_nifti_import \
         fuzz_nrrd_import fuzz_tiff_import fuzz_dicom_import fuzz_transfer_function; do
  mkdir -p "$out/$t"
done

# Small synthetic volumes, as raw (for octbuild and the raw importer) and NIfTI.
"$bin/octsample" -q knot --dims 20,18,16 -o "$work/knot.raw"
"$bin/octsample" -q marschner-lobb --dims 12,12,12 --float -o "$work/ml.raw"
"$bin/octsample" -q vessels --dims 24,24,40 -o "$work/vessels.raw"
"$bin/octsample" -q knot --dims 12,10,8 -o "$work/knot.nii"
"$bin/octsample" -q marschner-lobb --dims 9,8,7 --float -o "$work/ml.nii.gz"

# .octv: the golden files, and tiny files octbuild makes with several selections,
# small bricks and blocks of every size.
octv_seeds=("$root"/tests/golden/*.octv)
"$bin/octbuild" "$work/knot.raw" --dims 20,18,16 --type uint8 --brick 8 \
    --range low=1:100 --range high=100:255 -o "$work/knot.octv" >/dev/null
"$bin/octbuild" "$work/ml.raw" --dims 12,12,12 --type float32 --brick 8 \
    --range mid=0.3:0.7 -o "$work/ml.octv" >/dev/null
"$bin/octbuild" "$work/vessels.raw" --dims 24,24,40 --type uint8 --brick 8 \
    -o "$work/vessels.octv" >/dev/null
"$bin/octbuild" "$root/samples/demo.nii.gz" --brick 16 --range brain=40:255 \
    -o "$work/demo.octv" >/dev/null
octv_seeds+=("$work"/*.octv)
for t in fuzz_octv_open fuzz_block_extract fuzz_render; do
  cp "${octv_seeds[@]}" "$out/$t/"
done

# Raw: the entry's 6-byte prefix (fuzz/fuzz_entries.h), then the file. Byte 0 bit 3
# takes z from the file size; bits 0-1 pick uint8 (0) or float32 (3).
prefixed() {  # prefixed OUT BYTE0 HEADER X-1 Y-1 Z-1 THICKNESS-1 < file
  printf "$(printf '\\x%02x' "$2" "$3" "$4" "$5" "$6" "$7")" >"$1"
  cat >>"$1"
}
prefixed "$out/fuzz_raw_import/knot" 8 0 19 17 15 3 <"$work/knot.raw"
prefixed "$out/fuzz_raw_import/ml_float" 11 0 11 11 11 0 <"$work/ml.raw"
# brainsmall: its 62-byte header and the first 4 of 84 slices of 128x128.
head -c $((62 + 128 * 128 * 4)) "$brainsmall" |
  prefixed "$out/fuzz_raw_import/brainsmall_top" 8 62 127 127 0 1

# NIfTI: the demo as shipped (.nii.gz) and unpacked, and the small synthetic ones.
cp "$root/samples/demo.nii.gz" "$out/fuzz_nifti_import/"
gzip -dc "$root/samples/demo.nii.gz" >"$out/fuzz_nifti_import/demo.nii"
cp "$work/knot.nii" "$work/ml.nii.gz" "$out/fuzz_nifti_import/"

# NRRD: the synthetic volumes behind hand-written headers, attached raw and gzip, and
# detached (the entry splits at the blank line and names the rest input.data).
nrrd() {  # nrrd OUT TYPE SIZES ENCODING EXTRA-FIELDS < voxels
  printf 'NRRD0004\ntype: %s\ndimension: 3\nsizes: %s\nendian: little\nencoding: %s\n%b\n' \
    "$2" "$3" "$4" "$5" >"$1"
  cat >>"$1"
}
nrrd "$out/fuzz_nrrd_import/knot_raw.nrrd" uchar "20 18 16" raw \
  'space: LPS\nspace directions: (0.5,0.1,0) (0,0.5,0) (0,0,1)\nspace origin: (1,2,3)\n' \
  <"$work/knot.raw"
gzip -c "$work/ml.raw" |
  nrrd "$out/fuzz_nrrd_import/ml_gzip.nrrd" float "12 12 12" gzip 'spacings: 1 1 2\n'
nrrd "$out/fuzz_nrrd_import/vessels_detached" uchar "24 24 40" raw \
  'data file: input.data\nbyte skip: -1\n' <"$work/vessels.raw"

rm -rf "$work"
