# What both tools share: the progress bar and the one place errors are caught.
add_library(octvol_tools_common STATIC progress_bar.cpp tool_main.cpp)
target_include_directories(octvol_tools_common PUBLIC ${CMAKE_SOURCE_DIR}/tools ${CMAKE_SOURCE_DIR})
target_link_libraries(octvol_tools_common PUBLIC octvol_format PRIVATE octvol_warnings CLI11::CLI11)
