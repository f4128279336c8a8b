#!/usr/bin/env bash
# Installs octvol's build and test dependencies from Debian's packages (idempotent)
# and builds the project. Usage: scripts/setup.sh [--no-build] [BUILD_DIR]
set -euo pipefail

packages=(
  build-essential cmake pkg-config git
  libhdf5-dev hdf5-tools          # the .octv container, and h5dump for the interop test
  libzstd-dev                     # brick compression (HDF5 filter 32015)
  libxxhash-dev                   # per-brick checksums (XXH3-64)
  zlib1g-dev                      # reading .nii.gz input as a stream
  libcli11-dev                    # command-line parsing in tools/
  libglm-dev                      # vector and matrix math
  libtbb-dev                      # parallel loops on every core
  nlohmann-json3-dev              # provenance and --stats JSON
  libosmesa6-dev                  # offscreen OpenGL for texture mapping
  libopenimageio-dev              # image output (PNG, TIFF, EXR)
  libgtest-dev                    # the test suite
  libgdcm-dev                     # DICOM series input (compressed transfer syntaxes), and the tests' DICOM writer
  pybind11-dev python3-dev        # the Python module octvol (python/)
  python3-numpy python3-pytest    # the Python module's arrays, and its tests
  python3-nibabel                 # tests: our NIfTI reading and writing checked against nibabel's
  python3-openimageio             # tests: the Python module's renders compared with octrender's EXR
  python3-h5py                    # tests: .octv files as h5py users open them
  dpkg-dev                        # cpack -G DEB: dpkg-shlibdeps computes the package's Depends
  mricron-data                    # real input: ch2.nii.gz MRI head
  libvolpack1-dev                 # real input: brainsmall.den; VolPack, the peer in bench/
  libopenmpi-dev openmpi-bin      # octrender-mpi: sort-last parallel rendering over MPI (OCTVOL_MPI)
  procps                          # pgrep, for the killed-rank test (tests/mpi/killed_rank_test.sh)
  python3                         # bench/ scripts
  python3-matplotlib              # bench/evaluate.py and cache_bench.py: charts
  python3-vtk9                    # VTK's volume mappers, a peer raced in bench/ only (vtk_render.py)
  xvfb                            # an X display for VTK's offscreen GLX context (Debian's VTK has no OSMesa/EGL)
  clang-14 libclang-rt-14-dev     # the sanitized build and libFuzzer (-fsanitize=fuzzer)
  llvm-14                         # llvm-symbolizer: file and line in sanitizer reports
  clang-format-14                 # the format check scripts/test.sh runs (.clang-format)
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  echo "setup: installing ${missing[*]}"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

build=1
if [ "${1:-}" = "--no-build" ]; then build=0; shift; fi
BUILD_DIR="${1:-build}"
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
if ((build)); then
  cmake -S "$root" -B "$root/$BUILD_DIR" -DCMAKE_BUILD_TYPE=Release >/dev/null
  cmake --build "$root/$BUILD_DIR" -j"$(nproc)"
fi
