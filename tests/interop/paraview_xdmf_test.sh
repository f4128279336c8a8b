#!/usr/bin/env bash
# ParaView opens octbuild's XDMF sidecar: the same number of points and the same value
# range as `octbuild info` says, and the bounds of the world's origin and spacing.
# Usage: paraview_xdmf_test.sh BIN_DIR PLUGIN_DIR WORK_DIR. Exits 77 (ctest: skipped)
# with a message when ParaView's Python (pvbatch or pvpython; Debian's paraview and
# python3-paraview, not installed by scripts/setup.sh: they are large) is missing.
set -euo pipefail
bin=${1:?usage: paraview_xdmf_test.sh BIN_DIR PLUGIN_DIR WORK_DIR}
plugins=${2:?missing PLUGIN_DIR}
work=${3:?missing WORK_DIR}
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
ch2=/usr/share/mricron/templates/ch2.nii.gz

pv=""
for candidate in pvbatch pvpython; do
  if command -v "$candidate" >/dev/null && "$candidate" --version >/dev/null 2>&1 &&
    "$candidate" -c 'import paraview.simple' >/dev/null 2>&1; then
    pv=$candidate
    break
  fi
done
if [[ -z $pv ]]; then
  echo "SKIPPED: no ParaView Python (apt-get install paraview python3-paraview to run this check)"
  exit 77
fi
[[ -f $ch2 ]] || { echo "SKIPPED: $ch2 is missing (mricron-data)"; exit 77; }

rm -rf "$work" && mkdir -p "$work"
"$bin/octbuild" "$ch2" -q --levels 1 -o "$work/ch2.octv"
info=$("$bin/octbuild" info --json "$work/ch2.octv")
want=$(/usr/bin/python3 -c '
import json, sys
j = json.loads(sys.stdin.read())
d = j["dims"]; lo, hi = j["value_range"]; a = j["world"]["affine"]
print(d[0] * d[1] * d[2], repr(float(lo)), repr(float(hi)))
print(" ".join(repr(float(v)) for i in range(3) for v in (a[i][3], a[i][3] + (d[i] - 1) * a[i][i])))
' <<<"$info")
run=("$pv")
[[ -z ${DISPLAY:-} ]] && command -v xvfb-run >/dev/null && run=(xvfb-run -a "$pv")
got=$(HDF5_PLUGIN_PATH=$plugins "${run[@]}" "$here/paraview_xdmf.py" "$work/ch2.octv.xdmf" 2>"$work/pv.log") ||
  { cat "$work/pv.log"; echo "FAIL: $pv could not read the sidecar"; exit 1; }
echo "$got"
points=$(awk '$1 == "points" {print $2}' <<<"$got")
range=$(awk '$1 == "range" {print $2, $3}' <<<"$got")
bounds=$(awk '$1 == "bounds" {$1 = ""; print substr($0, 2)}' <<<"$got")
read -r want_points want_lo want_hi <<<"$(head -1 <<<"$want")"
want_bounds=$(tail -1 <<<"$want")
[[ $points == "$want_points" ]] || { echo "FAIL: ParaView read $points points, info says $want_points"; exit 1; }
[[ $range == "$want_lo $want_hi" ]] || { echo "FAIL: ParaView's range is $range, info says $want_lo $want_hi"; exit 1; }
[[ $bounds == "$want_bounds" ]] || { echo "FAIL: ParaView's bounds are $bounds, the affine gives $want_bounds"; exit 1; }
echo "ok: $points points, range $range, bounds $bounds"
