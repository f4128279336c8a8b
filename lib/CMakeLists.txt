# lib/: the method, one folder per stage. Knows nothing of command lines.
add_library(octvol_lib STATIC
  volume/dicom_file.cpp
  volume/dicom_source.cpp
  volume/hdf5_source.cpp
  volume/nifti_source.cpp
  volume/nrrd_header.cpp
  volume/nrrd_source.cpp
  volume/open_volume.cpp
  volume/memory_volume.cpp
  volume/raw_source.cpp
  volume/tiff_source.cpp
  volume/wide_source.cpp
  octree/leaf_grid.cpp
  octree/node_table.cpp
  select/block_ratios.cpp
  select/block_spool.cpp
  select/range_spec.cpp
  select/region_selector.cpp
  build/builder.cpp
  build/build_flags.cpp
  build/histogram_builder.cpp
  build/pyramid.cpp
  build/export.cpp
  build/nifti_writer.cpp
  build/file_info.cpp
  build/xdmf_sidecar.cpp
  shade/gradient.cpp
  shade/lighting.cpp
  shade/transfer_function.cpp
  shade/classifier.cpp
  shade/color_table.cpp
  shade/label_classifier.cpp
  shade/frame_shading.cpp
  view/camera.cpp
  view/clip_planes.cpp
  blocks/brick_cache.cpp
  blocks/block_scene.cpp
  blocks/block_order.cpp
  blocks/block_partition.cpp
  blocks/clip_box.cpp
  rc/ray_box.cpp
  rc/rc_template.cpp
  rc/renderer.cpp
  rc/sparse_rays.cpp
  util/peak_rss.cpp
  util/number_list.cpp
  util/slab_buffer.cpp
  util/text_file.cpp)
target_include_directories(octvol_lib PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
target_include_directories(octvol_lib PRIVATE ${HDF5_INCLUDE_DIRS})
# GDCM is private: only lib/volume/dicom_source.cpp includes it.
target_link_libraries(octvol_lib
  PUBLIC octvol_format octvol_image glm::glm TBB::tbb
  PRIVATE octvol_warnings hdf5::hdf5 ZLIB::ZLIB nlohmann_json::nlohmann_json gdcmMSFF)

# lib/image/: image buffers, output through OpenImageIO (only here), error metrics, and
# TIFF stacks read as volume slices.
add_library(octvol_image STATIC image/image.cpp image/metrics.cpp image/downsample.cpp image/composite.cpp
  image/background.cpp image/tiff_stack.cpp)
target_include_directories(octvol_image PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
target_link_libraries(octvol_image PUBLIC octvol_format PRIVATE octvol_warnings PkgConfig::OIIO)

# lib/tm/: texture mapping through OSMesa; the only target that sees GL.
add_library(octvol_tm STATIC
  tm/eye_cover.cpp
  tm/gl_backend.cpp
  tm/tm_renderer.cpp
  tm/zplane_template.cpp)
target_include_directories(octvol_tm PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
target_link_libraries(octvol_tm PUBLIC octvol_lib PRIVATE octvol_warnings PkgConfig::OSMESA)

# lib/render/: a whole render run (the frame loop, supersampling, comparisons, the
# report, the writer thread) over either renderer, so it links both; GL stays
# private to octvol_tm.
add_library(octvol_render STATIC
  render/frame_renderer.cpp
  render/frame_report.cpp
  render/frame_writer.cpp
  render/render_console.cpp
  render/level_of_detail.cpp
  render/render_args.cpp
  render/render_job.cpp
  render/real_values.cpp
  render/render_options.cpp
  render/supersample.cpp)
target_include_directories(octvol_render PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
target_link_libraries(octvol_render PUBLIC octvol_lib
  PRIVATE octvol_tm octvol_warnings nlohmann_json::nlohmann_json TBB::tbb Threads::Threads)

# lib/mpi/: sort-last parallel rendering over MPI (OCTVOL_MPI); the only target that sees MPI.
if(OCTVOL_MPI)
  add_library(octvol_mpi STATIC
    mpi/image_compositor.cpp
    mpi/mpi_render_job.cpp
    mpi/rank_failure.cpp)
  target_include_directories(octvol_mpi PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
  # The C API from C++: without these, OpenMPI's mpi.h pulls in its deprecated C++ bindings.
  target_compile_definitions(octvol_mpi PUBLIC OMPI_SKIP_MPICXX=1 MPICH_SKIP_MPICXX=1)
  target_link_libraries(octvol_mpi PUBLIC octvol_render octvol_lib MPI::MPI_C
    PRIVATE octvol_warnings nlohmann_json::nlohmann_json TBB::tbb)
endif()
