#include "lib/build/export.h"

#include <fcntl.h>
#include <tbb/parallel_for.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <vector>

#include "format/atomic_output.h"
#include "format/error.h"
#include "lib/build/nifti_writer.h"

namespace octvol {

namespace {

void writeAll(int fd, const uint8_t* p, size_t n, const std::string& path) {
  while (n > 0) {
    ssize_t w = ::write(fd, p, n);
    if (w < 0) {
      if (errno == EINTR) continue;
      throw IoError("cannot write " + path + ": " + std::strerror(errno));
    }
    p += w;
    n -= size_t(w);
  }
}

// Decompresses brick layer `bz` (every brick's checksum verified) into `layer` and
// gathers its slices, x fastest, into `rows`; returns how many slices it holds.
uint32_t gatherLayer(const format::OctvFile& file, uint32_t bz, std::vector<uint8_t>& layer,
                     uint8_t* rows) {
  const glm::u32vec3 dims = file.dims(), grid = file.brickGrid();
  const uint32_t b = file.brickSize();
  const size_t vb = format::voxelBytes(file.voxelType());
  const size_t rowBytes = size_t(dims.x) * vb;
  const size_t brickBytes = file.brickBytes();
  layer.resize(size_t(grid.x) * grid.y * brickBytes);
  tbb::parallel_for(uint32_t(0), grid.x * grid.y, [&](uint32_t i) {
    const glm::u32vec3 brick(i % grid.x, i / grid.x, bz);
    file.readBrick(file.brickIndex(brick), layer.data() + size_t(i) * brickBytes);
  });
  const uint32_t slices = std::min(b, dims.z - bz * b);
  for (uint32_t z = 0; z < slices; ++z)
    for (uint32_t y = 0; y < dims.y; ++y)
      for (uint32_t bx = 0; bx < grid.x; ++bx) {
        const uint32_t by = y / b;
        const uint8_t* src = layer.data() + (size_t(by) * grid.x + bx) * brickBytes +
                             ((size_t(z) * b + (y % b)) * b) * vb;
        const uint32_t x0 = bx * b, nx = std::min(b, dims.x - x0);
        std::memcpy(rows + (size_t(z) * dims.y + y) * rowBytes + size_t(x0) * vb, src, nx * vb);
      }
  return slices;
}

}  // namespace

void exportRaw(const format::OctvFile& file, const std::string& outPath,
               const ExportOptions& options) {
  format::AtomicOutput out(outPath, options.overwrite);
  int fd = ::open(out.tempPath().c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw IoError("cannot create " + out.tempPath() + ": " + std::strerror(errno));
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};

  const glm::u32vec3 dims = file.dims(), grid = file.brickGrid();
  const size_t vb = format::voxelBytes(file.voxelType());
  std::vector<uint8_t> layer;
  std::vector<uint8_t> rows(size_t(dims.x) * vb * dims.y * file.brickSize());
  for (uint32_t bz = 0; bz < grid.z; ++bz) {
    const uint32_t slices = gatherLayer(file, bz, layer, rows.data());
    const size_t bytes = size_t(slices) * dims.y * dims.x * vb;
    // Swapping is its own inverse: the readers' host-order conversion gives the output order.
    volume_detail::toHostOrder(rows.data(), bytes / vb, file.voxelType(), options.byteOrder);
    writeAll(fd, rows.data(), bytes, out.tempPath());
    if (options.progress) options.progress(double(bz + 1) / grid.z);
  }
  out.commit();
}

void exportNifti(const format::OctvFile& file, const std::string& outPath,
                 const ExportOptions& options, const std::optional<glm::dmat4>& affine,
                 SpaceUnit unit) {
  const format::FileHeader& fh = file.header();
  NiftiWriteHeader h;
  h.dims = file.dims();
  h.type = file.voxelType();
  h.spacing = glm::dvec3(fh.spacing[0], fh.spacing[1], fh.spacing[2]);
  h.sclSlope = fh.sclSlope;
  h.sclInter = fh.sclInter;
  h.spaceUnit = unit;
  h.affine = affine;
  h.description = "octvol export of " + std::filesystem::path(file.path()).filename().string();

  NiftiWriteOptions w;
  w.overwrite = options.overwrite;
  w.byteOrder = options.byteOrder;
  w.slabSlices = file.brickSize();  // one brick layer per slab
  w.progress = options.progress;
  std::vector<uint8_t> layer;
  writeNifti1(
      outPath, h,
      [&](uint32_t z0, uint32_t, void* dst) {
        gatherLayer(file, z0 / file.brickSize(), layer, static_cast<uint8_t*>(dst));
      },
      w);
}

}  // namespace octvol
