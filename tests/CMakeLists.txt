# One GoogleTest binary mirroring format/ and lib/, discovered by ctest.
find_package(GTest REQUIRED)
add_executable(octvol_tests
  test_util.cpp
  scenes.cpp
  format/reader_test.cpp
  format/writer_test.cpp
  format/spool_test.cpp
  format/zstd_filter_test.cpp
  format/h5dump_interop_test.cpp
  format/chunk_index_test.cpp
  format/world_test.cpp
  format/value_test.cpp
  format/golden_test.cpp
  volume/raw_source_test.cpp
  volume/wide_source_test.cpp
  volume/nifti_source_test.cpp
  volume/nrrd_source_test.cpp
  volume/hdf5_source_test.cpp
  volume/tiff_source_test.cpp
  volume/tiff_writer.cpp
  volume/dicom_source_test.cpp
  octree/node_table_test.cpp
  select/block_ratios_test.cpp
  select/region_selector_test.cpp
  build/roundtrip_test.cpp
  build/file_identity_test.cpp
  build/pyramid_test.cpp
  build/real_volumes_test.cpp
  build/nifti_writer_test.cpp
  build/histogram_test.cpp
  build/labels_test.cpp
  samples/generators_test.cpp
  samples/analytic_truth_test.cpp
  tools/cli_test.cpp
  tools/render_cli_test.cpp
  tools/ecosystem_cli_test.cpp
  image/image_test.cpp
  image/metrics_test.cpp
  image/downsample_test.cpp
  shade/transfer_function_test.cpp
  shade/classifier_test.cpp
  shade/color_table_test.cpp
  shade/gradient_test.cpp
  shade/lighting_test.cpp
  shade/frame_shading_test.cpp
  blocks/brick_cache_test.cpp
  blocks/block_partition_test.cpp
  rc/renderer_test.cpp
  rc/rc_template_test.cpp
  rc/sparse_rays_test.cpp
  view/camera_test.cpp
  render/render_job_test.cpp
  render/level_of_detail_test.cpp
  render/frame_writer_test.cpp
  render/world_space_test.cpp
  render/real_values_test.cpp
  render/clip_planes_test.cpp
  render/perspective_test.cpp
  render/label_map_test.cpp
  render/render_options_test.cpp
  tm/zplane_template_test.cpp
  tm/tm_renderer_test.cpp
  eval/failure_cases_test.cpp
  # Hardening (issues 6 and 17): damaged files, killed builds, concurrent use, bad command
  # lines, files never destroyed, full disks, hostile inputs and parameters.
  hardening/process.cpp
  hardening/corruption_test.cpp
  hardening/interruption_test.cpp
  hardening/concurrent_test.cpp
  hardening/bad_cli_test.cpp
  hardening/output_target_test.cpp
  hardening/run_files_test.cpp
  hardening/truncated_while_open_test.cpp
  hardening/input_test.cpp
  hardening/compare_test.cpp
  hardening/selection_note_test.cpp
  hardening/extreme_render_test.cpp
  fuzz/fuzz_regressions_test.cpp)
target_include_directories(octvol_tests PRIVATE ${PROJECT_SOURCE_DIR} ${HDF5_INCLUDE_DIRS})
target_link_libraries(octvol_tests PRIVATE octvol_lib octvol_tm octvol_render octvol_samples octvol_fuzz_entries octvol_warnings
  GTest::gtest GTest::gtest_main ${HDF5_C_LIBRARIES} ZLIB::ZLIB
  PkgConfig::OIIO  # tests/volume/tiff_writer.cpp writes the TIFF inputs
  gdcmMSFF)  # GDCM writes the DICOM series of tests/volume/dicom_source_test.cpp
target_compile_definitions(octvol_tests PRIVATE
  OCTVOL_BIN_DIR="${PROJECT_BINARY_DIR}/bin"
  OCTVOL_PLUGIN_DIR="${OCTVOL_PLUGIN_DIR}"
  OCTVOL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(octvol_tests octbuild octrender octsample h5zzstd_octvol)
include(GoogleTest)
if(OCTVOL_SANITIZE OR OCTVOL_FUZZ)
  # Sanitized builds run the suite as 4 GoogleTest shards, one process each: a
  # process here takes seconds to start (ASan over OpenImageIO's ~260 shared
  # libraries), and one per test would dominate CI. Leak suppressions and the
  # h5dump wrapper come from cmake/sanitizer_env.cmake.
  foreach(shard RANGE 3)
    add_test(NAME octvol_tests_shard${shard} COMMAND octvol_tests)
    set_tests_properties(octvol_tests_shard${shard} PROPERTIES TIMEOUT 1800
      ENVIRONMENT "GTEST_TOTAL_SHARDS=4;GTEST_SHARD_INDEX=${shard};${OCTVOL_SANITIZER_ENV}"
      ENVIRONMENT_MODIFICATION "PATH=path_list_prepend:${OCTVOL_SANITIZER_PATH_PREPEND}")
  endforeach()
else()
  gtest_discover_tests(octvol_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
endif()

# Sort-last rendering over MPI (OCTVOL_MPI): the same GoogleTest binary under
# mpirun with 1, 2, 3, 4, 6 and 8 ranks (more ranks than cores: --oversubscribe), and a
# run whose rank is killed mid-frame. OpenMPI refuses root unless told; CI runs as root.
if(OCTVOL_MPI)
  add_executable(octvol_mpi_tests mpi/mpi_render_test.cpp test_util.cpp scenes.cpp)
  target_include_directories(octvol_mpi_tests PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(octvol_mpi_tests PRIVATE octvol_mpi octvol_render octvol_lib
    octvol_warnings GTest::gtest nlohmann_json::nlohmann_json MPI::MPI_C)
  target_compile_definitions(octvol_mpi_tests PRIVATE
    OCTVOL_BIN_DIR="${PROJECT_BINARY_DIR}/bin" OCTVOL_PLUGIN_DIR="${OCTVOL_PLUGIN_DIR}"
    OCTVOL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  set(OCTVOL_MPI_ENV "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMPI_MCA_rmaps_base_oversubscribe=1")
  foreach(ranks 1 2 3 4 6 8)
    add_test(NAME MpiRender.ranks${ranks}
      COMMAND ${MPIEXEC_EXECUTABLE} --oversubscribe --bind-to none ${MPIEXEC_NUMPROC_FLAG} ${ranks}
              $<TARGET_FILE:octvol_mpi_tests>)
    set_tests_properties(MpiRender.ranks${ranks} PROPERTIES TIMEOUT 600 PROCESSORS 2
      ENVIRONMENT "${OCTVOL_MPI_ENV}")
  endforeach()
  add_test(NAME MpiRender.aKilledRankEndsTheJob
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/mpi/killed_rank_test.sh ${MPIEXEC_EXECUTABLE}
            ${PROJECT_BINARY_DIR}/bin)
  set_tests_properties(MpiRender.aKilledRankEndsTheJob PROPERTIES TIMEOUT 300 PROCESSORS 2
    ENVIRONMENT "${OCTVOL_MPI_ENV}")
  add_dependencies(octvol_mpi_tests octrender-mpi octbuild octsample)
endif()

# Installing, find_package(octvol), add_subdirectory and the .deb (tests/install/). Not in
# the sanitized trees: a consumer of the instrumented libraries would need their flags.
if(OCTVOL_INSTALL AND NOT OCTVOL_SANITIZE AND NOT OCTVOL_FUZZ)
  add_subdirectory(install)
endif()

# ParaView opens octbuild's XDMF sidecar (tests/interop/): skipped, saying so, where
# ParaView's Python is not installed (scripts/setup.sh does not install it: it is large).
add_test(NAME Interop.paraviewReadsTheXdmfSidecar
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/interop/paraview_xdmf_test.sh ${PROJECT_BINARY_DIR}/bin
          ${OCTVOL_PLUGIN_DIR} ${CMAKE_CURRENT_BINARY_DIR}/interop/paraview)
set_tests_properties(Interop.paraviewReadsTheXdmfSidecar PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77)
