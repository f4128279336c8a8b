# Install rules, the exported CMake package and the Debian package (included by the
# top-level CMakeLists.txt when OCTVOL_INSTALL is on, the default for a top-level build).
#
#   cmake --install build --prefix P   ->  P/bin/octbuild, octrender, octsample (and
#                                          octrender-mpi with OCTVOL_MPI)
#                                          P/include/octvol/{format,lib,samples}/...h
#                                          P/lib/libocvol_*.a, P/lib/cmake/octvol/
#                                          P/<OCTVOL_INSTALL_PLUGINDIR>/libh5zzstd_octvol.so
#   cpack -G DEB (in build/)           ->  octvol_<version>_amd64.deb, the same under /usr
#
# The installed tools need no HDF5_PLUGIN_PATH: the library registers the zstd filter
# in-process (format/zstd_filter.h). The plugin is for other HDF5 programs (h5dump,
# h5py) reading .octv files.
include(CMakePackageConfigHelpers)

set(OCTVOL_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/octvol CACHE STRING
    "Where the CMake package files go, relative to the prefix")

# --- The HDF5 plugin, where this HDF5 looks without HDF5_PLUGIN_PATH ----------------
# HDF5 searches H5_DEFAULT_PLUGINDIR, fixed when it was built and recorded in its
# H5pubconf.h, when HDF5_PLUGIN_PATH is unset. Debian 12's serial 1.10.8 says
# /usr/lib/x86_64-linux-gnu/hdf5/serial/plugins (the same path `strings` finds in
# libhdf5_serial.so.103; Debian's hdf5-filter-plugin-* packages install there);
# upstream's default is /usr/local/hdf5/lib/plugin. The plugin is installed at that
# path made relative to whichever of CMAKE_INSTALL_PREFIX or /usr it lies under, so
# the .deb (prefix /usr) puts it exactly there and h5dump reads .octv files with no
# setting; under another prefix it lands at the same relative place, where
# HDF5_PLUGIN_PATH must name it.
set(_octvol_default_plugindir "")
foreach(dir IN LISTS HDF5_INCLUDE_DIRS)
  if(EXISTS ${dir}/H5pubconf.h)
    file(STRINGS ${dir}/H5pubconf.h line REGEX "#define H5_DEFAULT_PLUGINDIR ")
    if(line MATCHES "H5_DEFAULT_PLUGINDIR \"([^\"]+)\"")
      set(_octvol_default_plugindir ${CMAKE_MATCH_1})
      break()
    endif()
  endif()
endforeach()
set(_octvol_plugindir ${CMAKE_INSTALL_LIBDIR}/hdf5/plugin)
if(_octvol_default_plugindir)
  foreach(base IN ITEMS ${CMAKE_INSTALL_PREFIX} /usr)
    cmake_path(IS_PREFIX base "${_octvol_default_plugindir}" NORMALIZE under)
    if(under)
      cmake_path(RELATIVE_PATH _octvol_default_plugindir BASE_DIRECTORY ${base}
                 OUTPUT_VARIABLE _octvol_plugindir)
      break()
    endif()
  endforeach()
endif()
set(OCTVOL_INSTALL_PLUGINDIR ${_octvol_plugindir} CACHE STRING
    "Where the HDF5 zstd plugin goes, relative to the prefix (default: HDF5's own \
H5_DEFAULT_PLUGINDIR, ${_octvol_default_plugindir}, relative to /usr)")
message(STATUS "octvol: HDF5 plugin installs to <prefix>/${OCTVOL_INSTALL_PLUGINDIR} "
               "(HDF5's default search path: ${_octvol_default_plugindir})")

# --- Tools, plugin, libraries, headers ----------------------------------------------
set(_octvol_tools octbuild octrender octsample)
if(OCTVOL_MPI)
  list(APPEND _octvol_tools octrender-mpi)
endif()
install(TARGETS ${_octvol_tools} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(TARGETS h5zzstd_octvol LIBRARY DESTINATION ${OCTVOL_INSTALL_PLUGINDIR})

# The static libraries carry their private dependencies as link-only items, so the
# warning flags target is exported with them (it adds nothing to a consumer's link).
set_target_properties(octvol_warnings PROPERTIES EXPORT_NAME warnings)
install(TARGETS ${OCTVOL_PUBLIC_LIBRARIES} EXPORT octvolTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/octvol)
install(TARGETS octvol_warnings EXPORT octvolTargets)
# format/hdf5_util.h and format/zstd_filter.h include <hdf5.h>: an installed consumer
# gets HDF5's include folder through octvol::format (inside this tree, HDF5 stays
# private to format/ and lib/volume/, as CONTRIBUTING.md says).
target_link_libraries(octvol_format PUBLIC $<INSTALL_INTERFACE:hdf5::hdf5>)

# Headers keep the source layout under include/octvol/, so an installed consumer writes
# the same #include "format/reader.h" or "lib/render/render_job.h" as the sources do.
install(DIRECTORY ${PROJECT_SOURCE_DIR}/format/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/octvol/format
        FILES_MATCHING PATTERN "*.h" PATTERN plugin EXCLUDE)
set(_octvol_lib_header_excludes)
if(NOT OCTVOL_MPI)
  set(_octvol_lib_header_excludes PATTERN mpi EXCLUDE)
endif()
install(DIRECTORY ${PROJECT_SOURCE_DIR}/lib/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/octvol/lib
        FILES_MATCHING PATTERN "*.h" ${_octvol_lib_header_excludes})
install(FILES ${PROJECT_SOURCE_DIR}/samples/generators.h ${PROJECT_SOURCE_DIR}/samples/analytic_truth.h
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/octvol/samples)

# --- The CMake package: find_package(octvol CONFIG) ---------------------------------
install(EXPORT octvolTargets NAMESPACE octvol:: DESTINATION ${OCTVOL_INSTALL_CMAKEDIR})
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/octvolConfig.cmake.in
  ${PROJECT_BINARY_DIR}/package/octvolConfig.cmake INSTALL_DESTINATION ${OCTVOL_INSTALL_CMAKEDIR})
# 0.x: a minor release may change the API, so only the same major.minor matches.
write_basic_package_version_file(${PROJECT_BINARY_DIR}/package/octvolConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/package/octvolConfig.cmake
              ${PROJECT_BINARY_DIR}/package/octvolConfigVersion.cmake
        DESTINATION ${OCTVOL_INSTALL_CMAKEDIR})

# --- The Debian package: cpack -G DEB ------------------------------------------------
# One package with the tools, the plugin, and what find_package(octvol) needs. Depends
# comes from dpkg-shlibdeps over the tools and the plugin; the -dev packages that a
# consumer of the CMake package needs (those octvolConfig.cmake looks for) are
# suggested, not required, so installing the tools stays small.
set(OCTVOL_PACKAGE_MAINTAINER
    "octvol maintainers <maintainers@users.noreply.octvol.example>"
    CACHE STRING "The Maintainer field of the Debian package")
set(CPACK_PACKAGE_NAME octvol)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "volume rendering by template-based octree projection")
# CPack puts the summary on the Description line and indents these lines under it.
set(CPACK_DEBIAN_PACKAGE_DESCRIPTION
    "octbuild converts raw, NIfTI-1 and HDF5 volumes into octree-volume files (.octv):
a min/max octree, lossless zstd-compressed bricks and block selections per
intensity range. octrender memory-maps such a file and renders it by
template-based raycasting or 3D texture mapping (OSMesa). octsample writes
synthetic test volumes.

Also included: the HDF5 zstd filter plugin (id 32015), installed where HDF5
looks by default, so HDF5 tools read .octv files; and the static libraries,
headers and CMake package for find_package(octvol).")
set(CPACK_PACKAGE_CONTACT ${OCTVOL_PACKAGE_MAINTAINER})
set(CPACK_DEBIAN_PACKAGE_MAINTAINER ${OCTVOL_PACKAGE_MAINTAINER})
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_PRIORITY optional)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_SUGGESTS
    "libhdf5-dev, libglm-dev, libtbb-dev, zlib1g-dev, nlohmann-json3-dev, libzstd-dev, \
libxxhash-dev, libopenimageio-dev, libosmesa6-dev, pkg-config")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_GENERATOR DEB)
include(CPack)
