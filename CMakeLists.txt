cmake_minimum_required(VERSION 3.22)
project(octvol VERSION 0.1.0 LANGUAGES C CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(OCTVOL_BUILD_TESTS "Build the GoogleTest suite" ON)
option(OCTVOL_WERROR "Treat warnings as errors" OFF)
option(OCTVOL_SANITIZE "Build and link everything with AddressSanitizer and UBSan" OFF)
option(OCTVOL_FUZZ "Build the libFuzzer targets in fuzz/ (clang; implies OCTVOL_SANITIZE)" OFF)

# Sanitizers apply to every target (libraries, tools, tests, the HDF5 plugin), so
# they are set before any target exists. OCTVOL_FUZZ adds coverage instrumentation
# to the same objects, so one tree serves the sanitized tests and the fuzz targets.
if(OCTVOL_FUZZ AND NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "OCTVOL_FUZZ needs clang (libFuzzer): configure with "
                      "-DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++")
endif()
if(OCTVOL_SANITIZE OR OCTVOL_FUZZ)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
  if(OCTVOL_FUZZ)
    add_compile_options(-fsanitize=fuzzer-no-link)
  endif()
  include(cmake/sanitizer_env.cmake)
endif()

# Warning flags live in one INTERFACE target that every octvol target links.
add_library(octvol_warnings INTERFACE)
target_compile_options(octvol_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow
  -Wconversion -Wno-sign-conversion $<$<BOOL:${OCTVOL_WERROR}>:-Werror>)

find_package(PkgConfig REQUIRED)
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(TBB REQUIRED)
find_package(ZLIB REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(nlohmann_json CONFIG REQUIRED)
find_package(glm CONFIG REQUIRED)
find_package(Threads REQUIRED)
# GDCM (Debian's libgdcm-dev), for DICOM series input: lib/volume/dicom_source.cpp only.
find_package(GDCM REQUIRED)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
pkg_check_modules(XXHASH REQUIRED IMPORTED_TARGET libxxhash)
# Debian's OpenImageIO CMake config names tools from another package; its .pc file
# is enough for the library.
pkg_check_modules(OIIO REQUIRED IMPORTED_TARGET OpenImageIO)
# Mesa's offscreen OpenGL, for texture mapping (lib/tm/ only).
pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET osmesa)
# MPI (Debian's OpenMPI), for octrender-mpi and lib/mpi/ only: on when found, except
# in the sanitized and fuzz trees (OpenMPI's own allocations would fill the leak
# reports). Nothing else depends on it.
find_package(MPI COMPONENTS C QUIET)
set(_octvol_mpi_default OFF)
if(MPI_C_FOUND AND NOT OCTVOL_SANITIZE AND NOT OCTVOL_FUZZ)
  set(_octvol_mpi_default ON)
endif()
option(OCTVOL_MPI "Build octrender-mpi: sort-last parallel rendering over MPI" ${_octvol_mpi_default})
if(OCTVOL_MPI AND NOT MPI_C_FOUND)
  message(FATAL_ERROR "OCTVOL_MPI is on but no MPI was found: install libopenmpi-dev and "
                      "openmpi-bin (scripts/setup.sh does), or configure with -DOCTVOL_MPI=OFF")
endif()
message(STATUS "octvol: OCTVOL_MPI=${OCTVOL_MPI} (octrender-mpi)")

# The git revision each file's provenance records, refreshed on every build.
add_custom_target(octvol_git_revision
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${CMAKE_SOURCE_DIR}
          -DOUT=${CMAKE_BINARY_DIR}/generated/git_revision.h -P ${CMAKE_SOURCE_DIR}/cmake/git_revision.cmake
  BYPRODUCTS ${CMAKE_BINARY_DIR}/generated/git_revision.h)

# HDF5 plugins built here land in one folder, so tests and users can point
# HDF5_PLUGIN_PATH at it.
set(OCTVOL_PLUGIN_DIR ${CMAKE_BINARY_DIR}/hdf5-plugins)

add_subdirectory(format)
add_subdirectory(lib)
add_subdirectory(samples)
add_subdirectory(tools/common)
add_subdirectory(tools/octbuild)
add_subdirectory(tools/octrender)
add_subdirectory(fuzz)
if(OCTVOL_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
