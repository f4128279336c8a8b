add_executable(octrender main.cpp render_command.cpp compare_command.cpp)
target_include_directories(octrender PRIVATE ${CMAKE_SOURCE_DIR}/tools)
target_link_libraries(octrender PRIVATE octvol_lib octvol_render octvol_tools_common octvol_warnings CLI11::CLI11 nlohmann_json::nlohmann_json)
set_target_properties(octrender PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
