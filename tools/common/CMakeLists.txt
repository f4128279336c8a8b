# What the tools share: the progress bar, the number lists of their flags, and the one
# place errors are caught.
add_library(octvol_tools_common STATIC info_command.cpp progress_bar.cpp tool_main.cpp)
target_include_directories(octvol_tools_common PUBLIC ${PROJECT_SOURCE_DIR}/tools ${PROJECT_SOURCE_DIR})
target_link_libraries(octvol_tools_common PUBLIC octvol_lib PRIVATE octvol_warnings nlohmann_json::nlohmann_json
  PUBLIC CLI11::CLI11)
