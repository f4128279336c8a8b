#include "lib/build/export.h"

#include <fcntl.h>
#include <tbb/parallel_for.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <glm/common.hpp>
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

}  // namespace

void readVoxels(const format::OctvFile& file, const glm::u32vec3& lo, const glm::u32vec3& hi,
                void* dst) {
  OCTVOL_CHECK(lo.x < hi.x && lo.y < hi.y && lo.z < hi.z);
  OCTVOL_CHECK(hi.x <= file.dims().x && hi.y <= file.dims().y && hi.z <= file.dims().z);
  const uint32_t b = file.brickSize();
  const size_t vb = format::voxelBytes(file.voxelType());
  const glm::u32vec3 first = lo / b, last = (hi - 1u) / b, count = last - first + 1u;
  const glm::u32vec3 box = hi - lo;
  uint8_t* out = static_cast<uint8_t*>(dst);
  // Each brick fills its own part of the box, so the bricks need no lock.
  tbb::parallel_for(uint64_t(0), uint64_t(count.x) * count.y * count.z, [&](uint64_t i) {
    const glm::u32vec3 brick =
        first + glm::u32vec3(uint32_t(i % count.x), uint32_t(i / count.x % count.y),
                             uint32_t(i / count.x / count.y));
    std::vector<uint8_t> voxels(file.brickBytes());
    file.readBrick(file.brickIndex(brick), voxels.data());
    const glm::u32vec3 from = glm::max(lo, brick * b), to = glm::min(hi, brick * b + b);
    for (uint32_t z = from.z; z < to.z; ++z)
      for (uint32_t y = from.y; y < to.y; ++y) {
        const uint8_t* src =
            voxels.data() +
            ((size_t(z - brick.z * b) * b + (y - brick.y * b)) * b + (from.x - brick.x * b)) * vb;
        uint8_t* row =
            out + ((size_t(z - lo.z) * box.y + (y - lo.y)) * box.x + (from.x - lo.x)) * vb;
        std::memcpy(row, src, size_t(to.x - from.x) * vb);
      }
  });
}

void exportRaw(const format::OctvFile& file, const std::string& outPath,
               const ExportOptions& options) {
  format::AtomicOutput out(outPath, options.overwrite);
  int fd = ::open(out.tempPath().c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw IoError("cannot create " + out.tempPath() + ": " + std::strerror(errno));
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};

  const glm::u32vec3 dims = file.dims();
  const uint32_t b = file.brickSize(), layers = file.brickGrid().z;
  const size_t vb = format::voxelBytes(file.voxelType());
  std::vector<uint8_t> rows(size_t(dims.x) * dims.y * b * vb);
  // One layer of bricks at a time: memory follows a slab of b slices, not the volume.
  for (uint32_t bz = 0; bz < layers; ++bz) {
    const uint32_t z0 = bz * b, slices = std::min(b, dims.z - z0);
    readVoxels(file, {0, 0, z0}, {dims.x, dims.y, z0 + slices}, rows.data());
    const size_t bytes = size_t(slices) * dims.y * dims.x * vb;
    // Swapping is its own inverse: the readers' host-order conversion gives the output order.
    volume_detail::toHostOrder(rows.data(), bytes / vb, file.voxelType(), options.byteOrder);
    writeAll(fd, rows.data(), bytes, out.tempPath());
    if (options.progress) options.progress(double(bz + 1) / layers);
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
  h.labels = file.labels();

  NiftiWriteOptions w;
  w.overwrite = options.overwrite;
  w.byteOrder = options.byteOrder;
  w.slabSlices = file.brickSize();  // one brick layer per slab
  w.progress = options.progress;
  const glm::u32vec3 dims = file.dims();
  writeNifti1(
      outPath, h,
      [&](uint32_t z0, uint32_t nz, void* dst) {
        readVoxels(file, {0, 0, z0}, {dims.x, dims.y, z0 + nz}, dst);
      },
      w);
}

}  // namespace octvol
