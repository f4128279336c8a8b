// Opens an .octv file through octvol's headers and libraries, prints its dims and
// voxel type ("dims 32x24x16 uint8"), and with a second argument renders a small
// raycast image there, which takes in the whole link closure of octvol::render.
// Built with OCTVOL_CONSUMER_FORMAT_ONLY it links octvol::format alone and only
// prints (the add_subdirectory test, which compiles octvol as it goes).
#include <cstdio>
#include <exception>

#include "format/error.h"
#include "format/reader.h"
#include "format/voxel_type.h"
#ifndef OCTVOL_CONSUMER_FORMAT_ONLY
#include "lib/render/render_job.h"
#include "lib/render/render_options.h"
#endif

int main(int argc, char** argv) {
  if (argc < 2 || argc > 3) {
    std::fprintf(stderr, "usage: octvol_consumer FILE.octv [IMAGE.png]\n");
    return 2;
  }
  try {
    auto file = octvol::format::OctvFile::open(argv[1]);
    const auto dims = file->dims();
    std::printf("dims %ux%ux%u %s\n", dims.x, dims.y, dims.z,
                octvol::format::voxelTypeName(file->voxelType()));
#ifndef OCTVOL_CONSUMER_FORMAT_ONLY
    if (argc == 3) {
      octvol::RenderOptions options;
      options.file = argv[1];
      options.output = argv[2];
      options.frame.camera.width = 64;
      options.frame.camera.height = 48;
      options.force = true;
      octvol::renderFrames(options);
      std::printf("rendered %s\n", argv[2]);
    }
#endif
  } catch (const std::exception& e) {
    std::fprintf(stderr, "octvol_consumer: %s\n", e.what());
    return 1;
  }
  return 0;
}
