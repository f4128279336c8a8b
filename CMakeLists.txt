cmake_minimum_required(VERSION 3.22)
project(octvol VERSION 0.1.0 LANGUAGES C CXX
  DESCRIPTION "Volume rendering by template-based octree projection")
include(GNUInstallDirs)

# A parent project that add_subdirectory()s octvol keeps its own build type, and gets
# the libraries (octvol::lib, ...) and tools without our tests or install rules.
if(PROJECT_IS_TOP_LEVEL AND NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(OCTVOL_BUILD_TESTS "Build the GoogleTest suite" ${PROJECT_IS_TOP_LEVEL})
option(OCTVOL_INSTALL "Install rules, the CMake package (find_package(octvol)) and CPack"
       ${PROJECT_IS_TOP_LEVEL})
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

# __FILE__ (in OCTVOL_CHECK's messages) relative to the source tree: messages name
# "lib/volume/raw_source.cpp", and no binary or installed file holds the tree's path.
add_compile_options(-ffile-prefix-map=${PROJECT_SOURCE_DIR}/=)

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
# The Python module `octvol` (python/): on when Python 3's development files and
# pybind11 are found, except in the sanitized and fuzz trees (a Python interpreter
# does not load an ASan-instrumented module). Debian's /usr/bin/python3 is preferred
# to one first on PATH (pyenv's), since its NumPy and pytest are the ones
# scripts/setup.sh installs; -DPython3_EXECUTABLE=... picks another.
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python3 COMPONENTS Interpreter Development.Module QUIET)
if(Python3_FOUND)
  find_package(pybind11 2.10 CONFIG QUIET)
endif()
set(_octvol_python_default OFF)
if(Python3_FOUND AND pybind11_FOUND AND NOT OCTVOL_SANITIZE AND NOT OCTVOL_FUZZ)
  set(_octvol_python_default ON)
endif()
option(OCTVOL_PYTHON "Build the Python module octvol (pybind11)" ${_octvol_python_default})
if(OCTVOL_PYTHON AND NOT (Python3_FOUND AND pybind11_FOUND))
  message(FATAL_ERROR "OCTVOL_PYTHON is on but Python 3's development files or pybind11 were not "
                      "found: install python3-dev and pybind11-dev (scripts/setup.sh does), or "
                      "configure with -DOCTVOL_PYTHON=OFF")
endif()
message(STATUS "octvol: OCTVOL_PYTHON=${OCTVOL_PYTHON} (Python module, ${Python3_EXECUTABLE})")

# The git revision each file's provenance records, refreshed on every build.
add_custom_target(octvol_git_revision
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
          -DOUT=${PROJECT_BINARY_DIR}/generated/git_revision.h -P ${PROJECT_SOURCE_DIR}/cmake/git_revision.cmake
  BYPRODUCTS ${PROJECT_BINARY_DIR}/generated/git_revision.h)

# HDF5 plugins built here land in one folder, so tests and users can point
# HDF5_PLUGIN_PATH at it.
set(OCTVOL_PLUGIN_DIR ${PROJECT_BINARY_DIR}/hdf5-plugins)

add_subdirectory(format)
add_subdirectory(lib)
add_subdirectory(samples)
add_subdirectory(tools/common)
add_subdirectory(tools/octbuild)
add_subdirectory(tools/octrender)
# The fuzz entries serve the fuzz targets and the tests' regression replay only.
if(OCTVOL_BUILD_TESTS OR OCTVOL_FUZZ)
  add_subdirectory(fuzz)
endif()
if(OCTVOL_BUILD_TESTS)
  enable_testing()
endif()

# The libraries under the names both a parent project (add_subdirectory) and an
# installed package (find_package) see: octvol::format, octvol::image, octvol::lib,
# octvol::tm, octvol::render, octvol::samples, and octvol::mpi with OCTVOL_MPI.
set(OCTVOL_PUBLIC_LIBRARIES octvol_format octvol_image octvol_lib octvol_tm octvol_render
                            octvol_samples)
if(OCTVOL_MPI)
  list(APPEND OCTVOL_PUBLIC_LIBRARIES octvol_mpi)
endif()
foreach(target IN LISTS OCTVOL_PUBLIC_LIBRARIES)
  string(REPLACE "octvol_" "" name ${target})
  set_target_properties(${target} PROPERTIES EXPORT_NAME ${name})
  add_library(octvol::${name} ALIAS ${target})
endforeach()
if(OCTVOL_INSTALL)
  include(cmake/octvol_install.cmake)
endif()
# After the install rules: tests/install/ reads the install locations they set.
if(OCTVOL_BUILD_TESTS)
  add_subdirectory(tests)
endif()
# After enable_testing(): python/ registers its pytest suite with ctest.
if(OCTVOL_PYTHON)
  add_subdirectory(python)
endif()
