# Installing and packaging, as a user meets them (tests/install/run_install_test.sh
# does each step): `cmake --install` into a prefix under this build folder, a program
# built against it with find_package(octvol), the installed octbuild reading its own
# .octv without HDF5_PLUGIN_PATH, a program that add_subdirectory()s the source tree,
# and the .deb from `cpack -G DEB`, unpacked and run. They use the built tree as it is
# (run them after a full build) and compile with -j2.
set(_octvol_install_test ${CMAKE_CURRENT_SOURCE_DIR}/run_install_test.sh)
set(_octvol_install_env
  "OCTVOL_TEST_CXX=${CMAKE_CXX_COMPILER}"
  "OCTVOL_TEST_CC=${CMAKE_C_COMPILER}"
  "OCTVOL_TEST_LAUNCHER=${CMAKE_CXX_COMPILER_LAUNCHER}"
  "OCTVOL_TEST_BUILD_TYPE=${CMAKE_BUILD_TYPE}"
  "OCTVOL_TEST_VERSION=${PROJECT_VERSION}"
  "OCTVOL_TEST_LIBDIR=${CMAKE_INSTALL_LIBDIR}"
  "OCTVOL_TEST_PLUGINDIR=${OCTVOL_INSTALL_PLUGINDIR}"
  "OCTVOL_TEST_MPI=${OCTVOL_MPI}")

# name, step, timeout (s)
foreach(test IN ITEMS "Install.prefix;install;120" "Install.findPackageConsumer;consumer;600"
                      "Install.octbuildReadsItsOutput;octv-input;120"
                      "Install.addSubdirectory;subdirectory;1800" "Install.debPackage;deb;600")
  list(GET test 0 name)
  list(GET test 1 step)
  list(GET test 2 timeout)
  add_test(NAME ${name}
    COMMAND bash ${_octvol_install_test} ${step} ${PROJECT_BINARY_DIR} ${CMAKE_CURRENT_BINARY_DIR}/${step})
  set_tests_properties(${name} PROPERTIES TIMEOUT ${timeout} ENVIRONMENT "${_octvol_install_env}")
endforeach()
# The consumer and octv-input steps use the prefix the install step fills.
set_tests_properties(Install.prefix PROPERTIES FIXTURES_SETUP octvol_install_prefix)
set_tests_properties(Install.findPackageConsumer Install.octbuildReadsItsOutput PROPERTIES
  FIXTURES_REQUIRED octvol_install_prefix)
# The steps that compile run two jobs.
set_tests_properties(Install.findPackageConsumer Install.addSubdirectory PROPERTIES PROCESSORS 2)
