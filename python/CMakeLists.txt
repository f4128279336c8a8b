# python/: the Python module `octvol` (OCTVOL_PYTHON), built as octvol.<EXT_SUFFIX> in
# build/python/, so that PYTHONPATH=build/python python3 -c 'import octvol' works.
# Installed into the interpreter's platform site-packages (Python3_SITEARCH, e.g.
# /usr/local/lib/python3.11/dist-packages), or OCTVOL_PYTHON_INSTALL_DIR when set
# (a path relative to CMAKE_INSTALL_PREFIX, or absolute).
pybind11_add_module(octvol_python MODULE
  octvol_module.cpp
  arguments.cpp
  build_call.cpp
  render_call.cpp)
set_target_properties(octvol_python PROPERTIES
  OUTPUT_NAME octvol
  LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python)
target_include_directories(octvol_python PRIVATE ${CMAKE_SOURCE_DIR})
target_link_libraries(octvol_python PRIVATE octvol_render octvol_lib octvol_warnings
  nlohmann_json::nlohmann_json TBB::tbb)
set(OCTVOL_PYTHON_INSTALL_DIR "${Python3_SITEARCH}" CACHE PATH
    "where `cmake --install` puts the octvol Python module")
install(TARGETS octvol_python LIBRARY DESTINATION ${OCTVOL_PYTHON_INSTALL_DIR})

# The pytest suite (python/tests/), one ctest test; it runs octbuild and octrender to
# compare with them, and needs NumPy, pytest, nibabel and OpenImageIO's Python module
# (python3-numpy, python3-pytest, python3-nibabel, python3-openimageio).
if(OCTVOL_BUILD_TESTS)
  add_test(NAME python.octvol
    COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/tests)
  set_tests_properties(python.octvol PROPERTIES TIMEOUT 300
    ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python;OCTVOL_BIN_DIR=${CMAKE_BINARY_DIR}/bin")
endif()
