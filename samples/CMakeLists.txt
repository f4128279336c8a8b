# samples/: the synthetic-volume generators (a library, so tests can call them)
# and the octsample tool that writes them to disk.
# The analytic ground truth renders through octvol_lib's camera, classifier and shading,
# supersampled as octvol_render does.
add_library(octvol_samples STATIC generators.cpp analytic_truth.cpp)
target_include_directories(octvol_samples PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
target_link_libraries(octvol_samples PUBLIC glm::glm octvol_lib PRIVATE octvol_render octvol_warnings TBB::tbb)

# octsample is a tool like octbuild: the tools' number lists, progress bar and signal clean-up.
add_executable(octsample octsample.cpp truth_command.cpp)
target_link_libraries(octsample PRIVATE octvol_samples octvol_tools_common octvol_warnings CLI11::CLI11 ZLIB::ZLIB)
set_target_properties(octsample PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
