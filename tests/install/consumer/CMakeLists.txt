# A program outside octvol that uses it as a library: found as an installed package
# (find_package), or, when OCTVOL_SOURCE_DIR is given, built from octvol's source tree
# (add_subdirectory). Either way it links the same octvol:: names. Used by the
# install tests (tests/install/run_install_test.sh).
cmake_minimum_required(VERSION 3.22)
project(octvol_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

set(OCTVOL_SOURCE_DIR "" CACHE PATH "octvol's source tree, to build it here instead of finding it")
if(OCTVOL_SOURCE_DIR)
  add_subdirectory(${OCTVOL_SOURCE_DIR} octvol)
else()
  find_package(octvol 0.1 CONFIG REQUIRED)
endif()

add_executable(octvol_consumer main.cpp)
if(OCTVOL_SOURCE_DIR)
  # Built from source here: octvol::format alone keeps the test's compile short (the
  # find_package test links the whole closure of octvol::render).
  target_compile_definitions(octvol_consumer PRIVATE OCTVOL_CONSUMER_FORMAT_ONLY)
  target_link_libraries(octvol_consumer PRIVATE octvol::format)
else()
  target_link_libraries(octvol_consumer PRIVATE octvol::render octvol::lib octvol::format)
endif()
