# format/: the .octv file (spec, writer, reader). Knows nothing of rendering.
add_library(octvol_format STATIC
  atomic_output.cpp
  brick_codec.cpp
  chunk_index.cpp
  hdf5_util.cpp
  mapped_file.cpp
  reader.cpp
  run_files.cpp
  spool.cpp
  value_histogram.cpp
  version.cpp
  voxel_type.cpp
  writer.cpp
  zstd_filter.c)
target_include_directories(octvol_format PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
target_include_directories(octvol_format PRIVATE ${HDF5_INCLUDE_DIRS})
target_compile_definitions(octvol_format PRIVATE OCTVOL_VERSION="${PROJECT_VERSION}")
target_include_directories(octvol_format PRIVATE ${PROJECT_BINARY_DIR}/generated)
add_dependencies(octvol_format octvol_git_revision)
target_link_libraries(octvol_format
  PUBLIC glm::glm
  PRIVATE octvol_warnings hdf5::hdf5 PkgConfig::ZSTD PkgConfig::XXHASH
          nlohmann_json::nlohmann_json)

# The zstd filter (id 32015) as an HDF5 plugin, so h5dump, h5py and any HDF5 tool
# read /voxels with HDF5_PLUGIN_PATH pointing at ${OCTVOL_PLUGIN_DIR}.
add_library(h5zzstd_octvol MODULE plugin/h5z_zstd_plugin.c zstd_filter.c)
target_include_directories(h5zzstd_octvol PRIVATE ${PROJECT_SOURCE_DIR} ${HDF5_INCLUDE_DIRS})
target_link_libraries(h5zzstd_octvol PRIVATE ${HDF5_C_LIBRARIES} PkgConfig::ZSTD)
set_target_properties(h5zzstd_octvol PROPERTIES
  LIBRARY_OUTPUT_DIRECTORY ${OCTVOL_PLUGIN_DIR} C_VISIBILITY_PRESET hidden)
