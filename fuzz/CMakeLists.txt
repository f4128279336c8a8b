# fuzz/: the fuzz entries (a library every build has, for the regression replay in
# tests/fuzz/) and, with OCTVOL_FUZZ, one libFuzzer executable per entry.
add_library(octvol_fuzz_entries STATIC fuzz_entries.cpp)
target_include_directories(octvol_fuzz_entries PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(octvol_fuzz_entries PUBLIC octvol_lib PRIVATE octvol_warnings ZLIB::ZLIB
  nlohmann_json::nlohmann_json)

if(OCTVOL_FUZZ)
  set(OCTVOL_FUZZ_TARGETS fuzz_octv_open fuzz_block_extract fuzz_render fuzz_raw_import
                          fuzz_nifti_import fuzz_nrrd_import fuzz_tiff_import fuzz_dicom_import
                          fuzz_transfer_function)
  foreach(target IN LISTS OCTVOL_FUZZ_TARGETS)
    add_executable(${target} fuzz_target.cpp)
    target_compile_definitions(${target} PRIVATE OCTVOL_FUZZ_TARGET="${target}")
    target_link_libraries(${target} PRIVATE octvol_fuzz_entries octvol_warnings)
    target_link_options(${target} PRIVATE -fsanitize=fuzzer)
    set_target_properties(${target} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/fuzz)
  endforeach()
endif()
