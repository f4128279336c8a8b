add_executable(octbuild main.cpp build_command.cpp export_command.cpp)
target_include_directories(octbuild PRIVATE ${PROJECT_SOURCE_DIR}/tools)
target_link_libraries(octbuild PRIVATE octvol_lib octvol_tools_common octvol_warnings CLI11::CLI11 nlohmann_json::nlohmann_json)
set_target_properties(octbuild PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
