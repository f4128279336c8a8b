#!/usr/bin/env bash
# The install tests: one step per ctest (tests/install/CMakeLists.txt), or by hand.
#
#   run_install_test.sh STEP BUILD_DIR WORK_DIR
#
#   install       cmake --install BUILD_DIR --prefix WORK_DIR/prefix, and checks what
#                 landed where (tools, plugin, headers, libraries, package files)
#   consumer      builds tests/install/consumer against that prefix (find_package),
#                 runs it on a volume made by the installed octsample and octbuild
#                 (dims printed, an image rendered), and renders with octrender
#   octv-input    the installed octbuild takes its own .octv (FILE.octv:/voxels) as
#                 input, with HDF5_PLUGIN_PATH naming an empty folder, so only the
#                 filter the library registers in-process can decode the bricks; the
#                 voxels come back byte for byte
#   subdirectory  builds the consumer with octvol as add_subdirectory(source tree),
#                 linking octvol::format only (a short compile), and runs it
#   deb           cpack -G DEB in BUILD_DIR; checks dpkg-deb -I (fields) and -c
#                 (files), extracts it with dpkg-deb -x and runs the extracted tools;
#                 h5dump reads the .octv's voxels through the extracted plugin.
#                 Nothing is installed on the system.
#
# The environment says how the build was made: OCTVOL_TEST_CXX, OCTVOL_TEST_CC,
# OCTVOL_TEST_LAUNCHER (may be empty), OCTVOL_TEST_BUILD_TYPE, OCTVOL_TEST_VERSION,
# OCTVOL_TEST_LIBDIR and OCTVOL_TEST_PLUGINDIR (relative to the prefix),
# OCTVOL_TEST_MPI (ON or OFF). Compiles use -j2.
set -euo pipefail

step=${1:?usage: run_install_test.sh STEP BUILD_DIR WORK_DIR}
build_dir=$(cd "${2:?missing BUILD_DIR}" && pwd)
work=${3:?missing WORK_DIR}
source_dir=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
mkdir -p "$work"
work=$(cd "$work" && pwd)
prefix=$(dirname "$work")/install/prefix # the install step's, for consumer and octv-input

fail() {
  echo "FAIL ($step): $*" >&2
  exit 1
}
need_file() { [[ -f $1 ]] || fail "missing $1"; }
need_exe() { [[ -x $1 ]] || fail "missing or not executable: $1"; }
# True when FILE starts with the PNG signature.
is_png() { [[ $(head -c 8 "$1" | od -An -tx1 | tr -d ' \n') == 89504e470d0a1a0a ]]; }

# A folder with no plugins: with HDF5_PLUGIN_PATH pointing here, HDF5 finds no zstd
# plugin anywhere (not even one installed in its default folder).
no_plugins=$work/no-plugins
mkdir -p "$no_plugins"
export HDF5_PLUGIN_PATH=$no_plugins

# CMake flags for a consumer build made as the tested build was.
consumer_flags=(-DCMAKE_BUILD_TYPE="${OCTVOL_TEST_BUILD_TYPE:-Release}")
[[ -n ${OCTVOL_TEST_CXX:-} ]] && consumer_flags+=(-DCMAKE_CXX_COMPILER="$OCTVOL_TEST_CXX")
[[ -n ${OCTVOL_TEST_CC:-} ]] && consumer_flags+=(-DCMAKE_C_COMPILER="$OCTVOL_TEST_CC")
if [[ -n ${OCTVOL_TEST_LAUNCHER:-} ]]; then
  consumer_flags+=(-DCMAKE_CXX_COMPILER_LAUNCHER="$OCTVOL_TEST_LAUNCHER"
    -DCMAKE_C_COMPILER_LAUNCHER="$OCTVOL_TEST_LAUNCHER")
fi

# A small volume written by BIN's octsample and converted by its octbuild: DIR/k.raw
# (24x20x16 uint8) and DIR/k.octv.
make_volume() {
  local bin=$1 dir=$2
  mkdir -p "$dir"
  "$bin/octsample" knot --dims 24,20,16 -o "$dir/k.raw" -f -q
  "$bin/octbuild" "$dir/k.raw" --dims 24,20,16 --type uint8 -o "$dir/k.octv" -f -q
  need_file "$dir/k.octv"
}

# Runs the consumer built in BUILD on DIR/k.octv and checks what it prints and draws.
run_consumer() {
  local consumer=$1/octvol_consumer dir=$2
  need_exe "$consumer"
  local out
  out=$("$consumer" "$dir/k.octv" "$dir/consumer.png") || fail "octvol_consumer failed: $out"
  echo "$out"
  grep -qx 'dims 24x20x16 uint8' <<<"$out" || fail "octvol_consumer printed '$out', not 'dims 24x20x16 uint8'"
  is_png "$dir/consumer.png" || fail "octvol_consumer wrote no PNG image"
}

case $step in
install)
  rm -rf "$prefix"
  cmake --install "$build_dir" --prefix "$prefix" >"$work/install.log" ||
    fail "cmake --install failed (is the whole tree built?); see $work/install.log"
  tools=(octbuild octrender octsample)
  [[ ${OCTVOL_TEST_MPI:-OFF} == ON ]] && tools+=(octrender-mpi)
  for tool in "${tools[@]}"; do need_exe "$prefix/bin/$tool"; done
  plugin=$prefix/${OCTVOL_TEST_PLUGINDIR:?}/libh5zzstd_octvol.so
  need_file "$plugin"
  nm -D --defined-only "$plugin" | grep -q ' H5PLget_plugin_info$' ||
    fail "$plugin does not export H5PLget_plugin_info"
  for header in format/reader.h format/error.h lib/volume/volume_source.h lib/render/render_job.h \
    lib/image/image.h samples/generators.h; do
    need_file "$prefix/include/octvol/$header"
  done
  libdir=$prefix/${OCTVOL_TEST_LIBDIR:?}
  for lib in format image lib tm render samples; do need_file "$libdir/liboctvol_$lib.a"; done
  for file in octvolConfig.cmake octvolConfigVersion.cmake octvolTargets.cmake; do
    need_file "$libdir/cmake/octvol/$file"
  done
  # Installed files must not point back into the build or source tree.
  if grep -rlF -e "$build_dir" -e "$source_dir" "$libdir/cmake/octvol" "$prefix/bin"; then
    fail "the files above name the build or source tree"
  fi
  echo "installed into $prefix"
  ;;

consumer)
  need_exe "$prefix/bin/octbuild"
  rm -rf "$work/build"
  cmake -S "$source_dir/tests/install/consumer" -B "$work/build" "${consumer_flags[@]}" \
    -DCMAKE_PREFIX_PATH="$prefix" >"$work/configure.log" ||
    fail "configuring the consumer failed; see $work/configure.log"
  grep -q "octvol_DIR:PATH=$prefix/" "$work/build/CMakeCache.txt" ||
    fail "find_package(octvol) did not find the installed package in $prefix"
  cmake --build "$work/build" -j2 >"$work/build.log" || fail "building the consumer failed; see $work/build.log"
  make_volume "$prefix/bin" "$work/data"
  run_consumer "$work/build" "$work/data"
  "$prefix/bin/octrender" render "$work/data/k.octv" -o "$work/data/octrender.png" --size 40x30 -f -q
  is_png "$work/data/octrender.png" || fail "the installed octrender wrote no PNG image"
  ;;

octv-input)
  need_exe "$prefix/bin/octbuild"
  bin=$prefix/bin
  make_volume "$bin" "$work"
  "$bin/octbuild" "$work/k.octv:/voxels" -o "$work/again.octv" -f -q ||
    fail "the installed octbuild cannot read its own output $work/k.octv:/voxels without HDF5_PLUGIN_PATH"
  "$bin/octbuild" export "$work/again.octv" -o "$work/again.raw" -f -q
  cmp "$work/k.raw" "$work/again.raw" || fail "k.octv -> again.octv changed the voxels"
  echo "octbuild read k.octv:/voxels with HDF5_PLUGIN_PATH=$no_plugins (no plugin)"
  ;;

subdirectory)
  # Kept between runs (configure again, build what changed), as a parent project would.
  rm -f "$work/build/CMakeCache.txt"
  cmake -S "$source_dir/tests/install/consumer" -B "$work/build" "${consumer_flags[@]}" \
    -DOCTVOL_SOURCE_DIR="$source_dir" -DOCTVOL_MPI="${OCTVOL_TEST_MPI:-OFF}" >"$work/configure.log" ||
    fail "configuring the consumer with add_subdirectory(octvol) failed; see $work/configure.log"
  # Below a parent project, octvol's tests and install rules are off by default.
  for option in OCTVOL_BUILD_TESTS OCTVOL_INSTALL; do
    grep -q "^$option:BOOL=OFF$" "$work/build/CMakeCache.txt" || fail "$option is not OFF under a parent project"
  done
  cmake --build "$work/build" -j2 --target octvol_consumer >"$work/build.log" ||
    fail "building the consumer with add_subdirectory(octvol) failed; see $work/build.log"
  make_volume "$build_dir/bin" "$work/data"
  out=$("$work/build/octvol_consumer" "$work/data/k.octv") || fail "octvol_consumer failed: $out"
  grep -qx 'dims 24x20x16 uint8' <<<"$out" || fail "octvol_consumer printed '$out', not 'dims 24x20x16 uint8'"
  ;;

deb)
  arch=$(dpkg --print-architecture)
  deb=$work/octvol_${OCTVOL_TEST_VERSION:?}_$arch.deb
  rm -rf "$work"/*.deb "$work/root"
  (cd "$build_dir" && cpack -G DEB -B "$work") >"$work/cpack.log" || fail "cpack -G DEB failed; see $work/cpack.log"
  need_file "$deb"
  info=$(dpkg-deb -I "$deb")
  echo "$info"
  field() { sed -n "s/^ $1: //p" <<<"$info"; }
  [[ $(field Package) == octvol ]] || fail "Package is '$(field Package)'"
  [[ $(field Version) == "$OCTVOL_TEST_VERSION" ]] || fail "Version is '$(field Version)'"
  [[ $(field Architecture) == "$arch" ]] || fail "Architecture is '$(field Architecture)'"
  [[ $(field Section) == science ]] || fail "Section is '$(field Section)'"
  [[ -n $(field Maintainer) ]] || fail "no Maintainer"
  [[ -n $(field Description) ]] || fail "no Description"
  # dpkg-shlibdeps: the C library and HDF5, zstd and OpenImageIO's runtime packages.
  depends=$(field Depends)
  for package in libc6 libhdf5 libzstd1 libopenimageio; do
    grep -q "$package" <<<"$depends" || fail "Depends lacks $package: $depends"
  done
  files=$(dpkg-deb -c "$deb" | awk '{print $NF}')
  for path in usr/bin/octbuild usr/bin/octrender usr/bin/octsample \
    "usr/${OCTVOL_TEST_PLUGINDIR:?}/libh5zzstd_octvol.so" usr/include/octvol/format/reader.h \
    usr/include/octvol/lib/render/render_job.h "usr/${OCTVOL_TEST_LIBDIR:?}/liboctvol_lib.a" \
    "usr/${OCTVOL_TEST_LIBDIR}/cmake/octvol/octvolConfig.cmake"; do
    grep -qx "\./$path" <<<"$files" || fail "the package lacks /$path"
  done
  dpkg-deb -x "$deb" "$work/root"
  bin=$work/root/usr/bin
  make_volume "$bin" "$work/data"
  "$bin/octrender" render "$work/data/k.octv" -o "$work/data/deb.png" --size 40x30 -f -q
  is_png "$work/data/deb.png" || fail "the packaged octrender wrote no PNG image"
  # Through the packaged plugin, h5dump decodes the zstd bricks of /voxels.
  if command -v h5dump >/dev/null; then
    HDF5_PLUGIN_PATH=$work/root/usr/$OCTVOL_TEST_PLUGINDIR h5dump -d /voxels "$work/data/k.octv" \
      >"$work/h5dump.log" 2>&1 || fail "h5dump cannot read /voxels with the packaged plugin; see $work/h5dump.log"
    ! grep -q 'error' "$work/h5dump.log" || fail "h5dump reported errors; see $work/h5dump.log"
  fi
  echo "built $deb; its tools render from $work/root"
  ;;

*) fail "unknown step (install, consumer, octv-input, subdirectory, deb)" ;;
esac
