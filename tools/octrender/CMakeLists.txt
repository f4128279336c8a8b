add_executable(octrender main.cpp render_command.cpp compare_command.cpp)
target_include_directories(octrender PRIVATE ${PROJECT_SOURCE_DIR}/tools)
target_link_libraries(octrender PRIVATE octvol_lib octvol_render octvol_tools_common octvol_warnings CLI11::CLI11 nlohmann_json::nlohmann_json)
set_target_properties(octrender PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)

# octrender-mpi: the render command across the ranks of an MPI job (OCTVOL_MPI).
if(OCTVOL_MPI)
  add_executable(octrender-mpi mpi_main.cpp render_command.cpp)
  target_include_directories(octrender-mpi PRIVATE ${PROJECT_SOURCE_DIR}/tools)
  target_link_libraries(octrender-mpi PRIVATE octvol_mpi octvol_render octvol_tools_common
    octvol_warnings CLI11::CLI11 MPI::MPI_C)
  set_target_properties(octrender-mpi PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
endif()
